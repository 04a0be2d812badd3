//! Defmodules (CLIPS 6.30 basic programming guide, section 10): each module owns
//! its constructs and sees another module's deftemplates only through an
//! `import` that the other's `export` allows. Visibility is transitive: a
//! module that exports `?ALL` passes on what it imports too (CLIPS does; checked
//! against CLIPS in tests/rules/probes/modules.clp).
//!
//! Deftemplates and defglobals are kept apart by module: deffunctions and
//! defrules share one namespace, which is the same for every program that does
//! not reuse a name in two modules (CLIPS's own examples do not).

use std::rc::Rc;

use super::error::{Echo, Pos, Result, RuleError};
use super::lexer::Sexp;

/// The kind of construct an export or import names; None in a [`Port`] is `?ALL`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Template,
    Global,
    Function,
}

/// One `(export ...)` or `(import M ...)` item: which kinds and which names
/// (None: every one).
#[derive(Clone, Debug)]
pub struct Port {
    pub kind: Option<Kind>,
    pub names: Option<Vec<Rc<str>>>,
}

impl Port {
    /// Whether the port passes `name` of `kind`; a kind that cannot be named in
    /// a port (None: deffacts, defrules) passes only through `?ALL`.
    fn allows_kind(&self, kind: Option<Kind>, name: &str) -> bool {
        self.kind.is_none_or(|k| Some(k) == kind)
            && self
                .names
                .as_ref()
                .is_none_or(|names| names.iter().any(|n| &**n == name))
    }
}

#[derive(Clone, Debug)]
pub struct Module {
    pub name: Rc<str>,
    pub exports: Vec<Port>,
    /// (the module imported from, what).
    pub imports: Vec<(usize, Port)>,
}

impl Module {
    pub fn new(name: &str) -> Module {
        Module {
            name: Rc::from(name),
            exports: Vec::new(),
            imports: Vec::new(),
        }
    }

    pub fn exports(&self, kind: Kind, name: &str) -> bool {
        self.exports_kind(Some(kind), name)
    }

    /// [`Module::exports`] for any construct kind (None: one no port can name).
    pub fn exports_kind(&self, kind: Option<Kind>, name: &str) -> bool {
        self.exports.iter().any(|p| p.allows_kind(kind, name))
    }

    /// The modules this one may take `name` from, in import order.
    pub fn sources<'a>(&'a self, kind: Kind, name: &'a str) -> impl Iterator<Item = usize> + 'a {
        self.sources_kind(Some(kind), name)
    }

    /// [`Module::sources`] for any construct kind (None: one no port can name).
    pub fn sources_kind<'a>(
        &'a self,
        kind: Option<Kind>,
        name: &'a str,
    ) -> impl Iterator<Item = usize> + 'a {
        self.imports
            .iter()
            .filter(move |(_, p)| p.allows_kind(kind, name))
            .map(|&(m, _)| m)
    }
}

/// The module whose construct `name` module `from` sees, where `defines(m)` says
/// whether module m has its own: `from` itself, or a module it imports from that
/// exports it, transitively, the first import first. `kind` is the construct's
/// (None for one no port can name). Each module is looked into once, which
/// bounds the walk on import cycles.
pub fn visible_in(
    modules: &[Module],
    from: usize,
    kind: Option<Kind>,
    name: &str,
    defines: impl Fn(usize) -> bool,
) -> Option<usize> {
    let mut seen = vec![false; modules.len()];
    let mut pending = vec![from];
    while let Some(module) = pending.pop() {
        if std::mem::replace(&mut seen[module], true) {
            continue;
        }
        if defines(module) {
            return Some(module);
        }
        let sources: Vec<usize> = modules[module]
            .sources_kind(kind, name)
            .filter(|&m| modules[m].exports_kind(kind, name))
            .collect();
        pending.extend(sources.into_iter().rev());
    }
    None
}

/// `M::name` split into (Some(M), name); a plain name is (None, name).
pub fn split_name(name: &str) -> (Option<&str>, &str) {
    match name.split_once("::") {
        Some((m, n)) => (Some(m), n),
        None => (None, name),
    }
}

impl Kind {
    /// The kind a construct keyword may be exported as; None for one no port can
    /// name (deffacts, defrules).
    pub fn of(construct: &str) -> Option<Kind> {
        match construct {
            "deftemplate" => Some(Kind::Template),
            "defglobal" => Some(Kind::Global),
            "deffunction" | "defgeneric" => Some(Kind::Function),
            _ => None,
        }
    }

    pub fn construct(self) -> &'static str {
        match self {
            Kind::Template => "deftemplate",
            Kind::Global => "defglobal",
            Kind::Function => "deffunction",
        }
    }
}

/// Parse `(defmodule NAME ["comment"] (export ...) (import M ...) ...)`, given
/// the modules defined so far (a module imports only from those) and whether
/// module m has a construct of a kind and name (its own or one it imports).
///
/// An import must take something, as CLIPS checks when it reads it: the module
/// must export something, an import of a kind's `?ALL` needs an export of that
/// kind, and a named construct must be defined there already and exported.
pub fn parse_defmodule(
    items: &[Sexp],
    pos: Pos,
    modules: &[Module],
    defined: &dyn Fn(usize, Kind, &str) -> bool,
) -> Result<Module> {
    let find = |name: &str| modules.iter().position(|m| &*m.name == name);
    let bad = |pos: Pos, what: &str| {
        RuleError::at(pos, "MODULPSR1", format!("Syntax Error: defmodule {what}"))
    };
    let name = items
        .get(1)
        .and_then(Sexp::symbol)
        .ok_or_else(|| bad(pos, "needs a name"))?;
    let mut module = Module::new(name);
    let mut at = 2;
    if matches!(
        items.get(at),
        Some(Sexp::Atom(
            super::lexer::Atom::Value(super::value::Value::Str(_)),
            _
        ))
    ) {
        at += 1;
    }
    let syntax = |pos: Pos, what: &str| {
        RuleError::at(
            pos,
            "PRNTUTIL2",
            format!("Syntax Error:  Check appropriate syntax for {what}."),
        )
    };
    for item in &items[at..] {
        let list = item
            .list()
            .ok_or_else(|| syntax(item.pos(), "defmodule").echo(Echo::Token(item.pos())))?;
        let (rest, from) = match item.head() {
            Some("export") => (&list[1..], None),
            Some("import") => {
                let m = list.get(1).and_then(Sexp::symbol).ok_or_else(|| {
                    let head = list[0].pos();
                    syntax(head, "defmodule import specification").echo(Echo::TokenClose(head))
                })?;
                let id = find(m).ok_or_else(|| {
                    // CLIPS prints this one without its blank line first.
                    let mut e = RuleError::at(
                        list[1].pos(),
                        "PRNTUTIL1",
                        format!("Unable to find defmodule {m}."),
                    )
                    .echo(Echo::Token(list[1].pos()));
                    e.phase = super::error::Phase::Counted;
                    e
                })?;
                if modules[id].exports.is_empty() {
                    return Err(RuleError::at(
                        list[1].pos(),
                        "MODULPSR1",
                        format!("Module {m} does not export any constructs."),
                    )
                    .echo(Echo::Token(list[1].pos())));
                }
                (&list[2..], Some(id))
            }
            _ => {
                return Err(bad(
                    item.pos(),
                    "expects (export ...) or (import MODULE ...)",
                ))
            }
        };
        let port = parse_port(rest, item.pos())?;
        // `?NONE` names nothing.
        let Some(port) = port else { continue };
        if let (Some(m), Some(kind)) = (from, port.kind) {
            let source = &modules[m];
            let refuse = |what: String| {
                let text = format!("Module {} does not export {what}.", source.name);
                Err(RuleError::at(item.pos(), "MODULPSR1", text).echo(Echo::Through(item.pos())))
            };
            match &port.names {
                None if !source
                    .exports
                    .iter()
                    .any(|p| p.kind.is_none_or(|k| k == kind)) =>
                {
                    return refuse(format!("any {} constructs", kind.construct()));
                }
                None => {}
                Some(names) => {
                    if let Some(n) = names
                        .iter()
                        .find(|n| !defined(m, kind, n) || !source.exports(kind, n))
                    {
                        return refuse(format!("the {} {n}", kind.construct()));
                    }
                }
            }
        }
        match from {
            None => module.exports.push(port),
            Some(m) => module.imports.push((m, port)),
        }
    }
    Ok(module)
}

/// `?ALL`, `?NONE`, `deftemplate ?ALL`, `deftemplate a b`...; None for `?NONE`.
fn parse_port(rest: &[Sexp], pos: Pos) -> Result<Option<Port>> {
    let word = |s: &Sexp| match s {
        Sexp::Atom(super::lexer::Atom::Var(v), _) => Some(format!("?{v}")),
        other => other.symbol().map(str::to_string),
    };
    let bad = || {
        RuleError::at(
            pos,
            "MODULPSR1",
            "Syntax Error: expected ?ALL, ?NONE or a construct type (deftemplate, defglobal, deffunction) and names",
        )
    };
    let first = rest.first().and_then(word).ok_or_else(bad)?;
    let kind = match first.as_str() {
        "?ALL" if rest.len() == 1 => {
            return Ok(Some(Port {
                kind: None,
                names: None,
            }))
        }
        "?NONE" if rest.len() == 1 => return Ok(None),
        "deftemplate" => Kind::Template,
        "defglobal" => Kind::Global,
        "deffunction" => Kind::Function,
        _ => return Err(bad()),
    };
    let names: Vec<String> = rest[1..]
        .iter()
        .map(|s| word(s).ok_or_else(bad))
        .collect::<Result<_>>()?;
    match names.as_slice() {
        [one] if one == "?ALL" => Ok(Some(Port {
            kind: Some(kind),
            names: None,
        })),
        [one] if one == "?NONE" => Ok(None),
        [] => Err(bad()),
        list => Ok(Some(Port {
            kind: Some(kind),
            names: Some(list.iter().map(|n| Rc::from(n.as_str())).collect()),
        })),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rules::facts::{Template, Templates};
    use crate::rules::lexer::read_all;

    fn define(t: &mut Templates, text: &str) -> Result<()> {
        let form = read_all(text)?.remove(0);
        let items = form.list().expect("a list").to_vec();
        let m = parse_defmodule(&items, form.pos(), &t.modules, &|_, _, _| true)?;
        t.modules.push(m);
        t.current = t.modules.len() - 1;
        Ok(())
    }

    #[test]
    fn templates_resolve_through_exports_and_imports() {
        let mut t = Templates::default();
        t.modules[0].exports.push(Port {
            kind: Some(Kind::Template),
            names: Some(vec![Rc::from("shared")]),
        });
        let shared = t.add(Template::implied("shared"));
        let private = t.add(Template::implied("private"));
        define(&mut t, "(defmodule A (import MAIN ?ALL) (export ?ALL))").unwrap();
        let own = t.add(Template::implied("own"));
        define(&mut t, "(defmodule B (import A deftemplate ?ALL))").unwrap();
        // B sees A's own template and, through A's export ?ALL, MAIN's exported one.
        assert_eq!(t.get("own"), Some(own));
        assert_eq!(t.get("shared"), Some(shared));
        // MAIN does not export `private`; a qualified name still names it.
        assert_eq!(t.get("private"), None);
        assert_eq!(t.get("MAIN::private"), Some(private));
        // A qualified name must exist: no implied template is made for it.
        assert!(t.implied("MAIN::nothing").is_err());
        assert!(t.implied("NOPE::nothing").is_err());
        // An ordered fact unknown in B gets its own implied template there.
        let local = t.implied("private").unwrap();
        assert_ne!(local, private);
        assert_eq!(t.list[local].module, t.current);
        t.current = 0;
        assert_eq!(t.get("own"), None, "MAIN imports nothing");
        assert!(!t.is_visible(own) && t.is_visible(private));
    }

    #[test]
    fn bad_defmodules_are_refused_with_the_place() {
        let mut t = Templates::default();
        let err = define(&mut t, "(defmodule A (import NOPE ?ALL))").unwrap_err();
        assert!(err.message.contains("NOPE"), "{}", err.message);
        let err = define(&mut t, "(defmodule A (export deftemplate))").unwrap_err();
        assert!(err.message.contains("?ALL"), "{}", err.message);
        let err = define(&mut t, "(defmodule A (share ?ALL))").unwrap_err();
        assert!(err.message.contains("export"), "{}", err.message);
        // ?NONE names nothing.
        define(&mut t, "(defmodule A (export ?NONE))").unwrap();
        assert!(t.modules[1].exports.is_empty());
    }
}
