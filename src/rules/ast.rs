//! The compiled forms the parser produces and the later stages read:
//! expressions with variables resolved to frame slots ([`Expr`]), facts to
//! assert ([`FactSpec`]) and the parts of a rule's left-hand side ([`Ce`],
//! [`Pattern`], [`Field`]). A leaf: it names values, positions and
//! s-expressions only.

use std::rc::Rc;

use super::error::Pos;
use super::lexer::Sexp;
use super::value::Value;

/// A compiled expression; variables are slots of the rule or function frame.
#[derive(Clone, Debug)]
pub enum Expr {
    Const(Value),
    Local(usize),
    /// A `?x` of a top-level command (or another expression read outside a
    /// construct), which may be read before a `bind` gives it a value:
    /// CLIPS's EVALUATN1 then names it.
    TopLocal(usize, Rc<str>),
    /// `$?x` in an expression: like Local, but spliced into facts and create$.
    MultiLocal(usize),
    Global(Rc<str>),
    Call(Box<Call>),
    If(Box<Expr>, Vec<Expr>, Vec<Expr>),
    While(Box<Expr>, Vec<Expr>),
    /// (loop-for-count (?i from to) do ...); the slot is None without a variable.
    Loop(Option<usize>, Box<Expr>, Box<Expr>, Vec<Expr>),
    /// (progn$ (?x list) ...): the item slot, the index slot (?x-index).
    Progn(usize, usize, Box<Expr>, Vec<Expr>),
    Switch(Box<Expr>, Vec<(Expr, Vec<Expr>)>, Vec<Expr>),
    Bind(Target, Vec<Expr>),
    Assert(Vec<FactSpec>, Pos),
    /// (modify ?f (slot v...)) or (duplicate ...) when the flag is set.
    Modify(bool, Box<Expr>, Vec<(Rc<str>, Vec<Expr>)>, Pos),
    /// A fact-set query: `(do-for-all-facts ((?f person)) (> ?f:age 30) ...)`.
    Query(Box<Query>),
    /// `?f:slot` inside a fact-set query: the slot of the fact in the frame
    /// slot (`implied` for an ordered fact's fields).
    FactSlot(usize, Rc<str>, Pos),
}

impl Expr {
    /// Calls `f` on this expression and on every expression inside it, the
    /// outer first. Expressions nest no deeper than the lists they are read
    /// from, which the lexer bounds ([`super::lexer::MAX_NESTING`]).
    pub fn visit(&self, f: &mut dyn FnMut(&Expr)) {
        f(self);
        let all = |es: &[Expr], f: &mut dyn FnMut(&Expr)| es.iter().for_each(|e| e.visit(f));
        match self {
            Expr::Const(_) | Expr::Local(_) | Expr::TopLocal(..) | Expr::MultiLocal(_) => {}
            Expr::Global(_) => {}
            Expr::FactSlot(..) => {}
            Expr::Call(c) => all(&c.args, f),
            Expr::If(c, then, otherwise) => {
                c.visit(f);
                all(then, f);
                all(otherwise, f);
            }
            Expr::While(c, body) => {
                c.visit(f);
                all(body, f);
            }
            Expr::Loop(_, from, to, body) => {
                from.visit(f);
                to.visit(f);
                all(body, f);
            }
            Expr::Progn(_, _, list, body) => {
                list.visit(f);
                all(body, f);
            }
            Expr::Switch(on, cases, default) => {
                on.visit(f);
                for (case, body) in cases {
                    case.visit(f);
                    all(body, f);
                }
                all(default, f);
            }
            Expr::Bind(_, values) => all(values, f),
            Expr::Assert(specs, _) => specs
                .iter()
                .for_each(|s| s.slots.iter().for_each(|(_, es)| all(es, f))),
            Expr::Modify(_, fact, slots, _) => {
                fact.visit(f);
                slots.iter().for_each(|(_, es)| all(es, f));
            }
            Expr::Query(q) => {
                q.query.visit(f);
                all(&q.actions, f);
            }
        }
    }
}

/// CLIPS's fact-set query functions (factqury.c).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QueryKind {
    /// `any-factp`: TRUE when some fact set satisfies the query.
    Any,
    /// `find-fact`: the first such fact set, as a multifield.
    Find,
    /// `find-all-facts`: all of them, one after another in one multifield.
    FindAll,
    /// `do-for-fact`: the actions for the first such fact set.
    DoFor,
    /// `do-for-all-facts`: the actions for each, as each is found.
    DoForAll,
    /// `delayed-do-for-all-facts`: the actions for each, after all are found.
    DelayedDoForAll,
}

impl QueryKind {
    pub fn of(name: &str) -> Option<QueryKind> {
        Some(match name {
            "any-factp" => QueryKind::Any,
            "find-fact" => QueryKind::Find,
            "find-all-facts" => QueryKind::FindAll,
            "do-for-fact" => QueryKind::DoFor,
            "do-for-all-facts" => QueryKind::DoForAll,
            "delayed-do-for-all-facts" => QueryKind::DelayedDoForAll,
            _ => return None,
        })
    }

    /// Whether the function takes actions after its query.
    pub fn acts(self) -> bool {
        matches!(
            self,
            QueryKind::DoFor | QueryKind::DoForAll | QueryKind::DelayedDoForAll
        )
    }
}

/// A fact-set query: each member's frame slot with the templates its facts
/// are drawn from (in the order given), the query, and the actions.
#[derive(Clone, Debug)]
pub struct Query {
    pub kind: QueryKind,
    pub members: Vec<(usize, Vec<usize>)>,
    pub query: Expr,
    pub actions: Vec<Expr>,
}

#[derive(Clone, Debug)]
pub enum Target {
    Local(usize),
    Global(Rc<str>),
}

#[derive(Clone, Debug)]
pub struct Call {
    pub name: Rc<str>,
    pub args: Vec<Expr>,
    pub pos: Pos,
    /// Comparisons and arithmetic on two arguments, decided at compile
    /// time so the hot path of matching needs no name lookup.
    pub op: Option<Op>,
    /// `$?x` arguments are spliced into the call: compiled while
    /// `set-sequence-operator-recognition` was on, as CLIPS decides it then.
    pub splice: bool,
    /// The name was a deffunction's or a generic's when the call was compiled
    /// (a generic that overloads a built-in takes only the calls compiled
    /// after it, as in CLIPS).
    pub user: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op {
    Lt,
    Gt,
    Le,
    Ge,
    NumEq,
    NumNe,
    Eq,
    Neq,
    Add,
    Sub,
    Mul,
}

impl Op {
    /// The operator a call of `name` with `args` arguments compiles to, if any.
    pub(crate) fn of(name: &str, args: usize) -> Option<Op> {
        if args != 2 {
            return None;
        }
        Some(match name {
            "<" => Op::Lt,
            ">" => Op::Gt,
            "<=" => Op::Le,
            ">=" => Op::Ge,
            "=" => Op::NumEq,
            "<>" | "!=" => Op::NumNe,
            "eq" => Op::Eq,
            "neq" => Op::Neq,
            "+" => Op::Add,
            "-" => Op::Sub,
            "*" => Op::Mul,
            _ => return None,
        })
    }
}

/// A fact to assert: its template and the expressions of each given slot
/// (an ordered fact gives slot 0, its fields).
#[derive(Clone, Debug)]
pub struct FactSpec {
    pub template: usize,
    pub slots: Vec<(usize, Vec<Expr>)>,
    pub pos: Pos,
}

/// A term of a field constraint, with `~` in front when `negated`.
#[derive(Clone, Debug)]
pub struct Term {
    pub negated: bool,
    pub kind: TermKind,
}

#[derive(Clone, Debug)]
pub enum TermKind {
    Literal(Value),
    Var(String),
    Predicate(Sexp),
    ReturnValue(Sexp),
}

/// One field of a pattern: `?x&~red|blue`, `$?rest`, `?`, a literal...
#[derive(Clone, Debug)]
pub struct Field {
    pub multi: bool,
    /// The variable the whole field binds (a leading `?x` or `?x&...`).
    pub bind: Option<String>,
    /// Alternatives (`|`) of conjunctions (`&`); empty means "anything".
    pub alternatives: Vec<Vec<Term>>,
    pub pos: Pos,
}

#[derive(Clone, Debug)]
pub enum PatternPart {
    Single(usize, Field),
    Multi(usize, Vec<Field>),
}

#[derive(Clone, Debug)]
pub struct Pattern {
    pub address: Option<String>,
    pub template: usize,
    pub parts: Vec<PatternPart>,
    pub pos: Pos,
}

#[derive(Clone, Debug)]
pub enum Ce {
    Pattern(Pattern),
    Not(Box<Ce>),
    Exists(Vec<Ce>),
    And(Vec<Ce>),
    Or(Vec<Ce>),
    Test(Sexp),
}

#[derive(Clone, Debug)]
pub struct RuleAst {
    pub name: String,
    pub comment: Option<String>,
    pub salience: Option<Sexp>,
    pub auto_focus: bool,
    pub lhs: Vec<Ce>,
    /// How many CEs at the start of `lhs` were inside `(logical ...)`.
    pub logical: usize,
    pub rhs: Vec<Sexp>,
    pub pos: Pos,
}

/// How many arguments a built-in function takes. CLIPS counts them when it reads
/// the call, and asmplan again when it runs it (a `$?x` spliced in may change the
/// count). `Own`: the function checks its arguments itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Arity {
    Exactly(usize),
    AtLeast(usize),
    Between(usize, usize),
    Own,
}

impl Arity {
    /// CLIPS's message when `name` is called with `n` arguments it does not take.
    pub fn refuses(self, name: &str, n: usize) -> Option<String> {
        let (min, max) = match self {
            Arity::Exactly(k) => (k, Some(k)),
            Arity::AtLeast(k) => (k, None),
            Arity::Between(lo, hi) => (lo, Some(hi)),
            Arity::Own => return None,
        };
        let expected = match max {
            Some(m) if m == min && n != m => format!("exactly {m}"),
            _ if n < min => format!("at least {min}"),
            Some(m) if n > m => format!("no more than {m}"),
            _ => return None,
        };
        Some(format!("Function {name} expected {expected} argument(s)"))
    }
}
