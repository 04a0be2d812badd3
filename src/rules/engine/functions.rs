//! Built-in functions of the subset: arithmetic and comparison, type
//! predicates, multifield and string functions, printout/format/read, and
//! the fact and agenda functions callable from a rule (CLIPS's bmathfun.c,
//! prdctfun.c, multifun.c, strngfun.c, iofun.c). [`BUILTINS`] is the one table of
//! them, as CLIPS's `DefineFunction` calls are: name, arity and function, so that the
//! parser's list of known functions is the table itself.

use super::matches::Detail;
use super::Engine;
use crate::rules::agenda::Strategy;
pub use crate::rules::ast::Arity;
use crate::rules::clib_rand::ClibRand;
use crate::rules::error::{Result, RuleError, Unwound};
use crate::rules::facts::Fact;
use crate::rules::modules::split_name;
use crate::rules::router::read_token;
use crate::rules::textpro::FetchError;
use crate::rules::value::{format_e, format_g, Value};
use std::cmp::Ordering::{Equal, Greater, Less};

/// Every built-in function of the subset.
pub const BUILTINS: &[Builtin] = &[
    Builtin {
        names: &["eq"],
        arity: Arity::AtLeast(2),
        call: |_e, _name, a| Ok(Value::bool(a[1..].iter().all(|v| *v == a[0]))),
    },
    Builtin {
        names: &["neq"],
        arity: Arity::AtLeast(2),
        call: |_e, _name, a| Ok(Value::bool(a[1..].iter().all(|v| *v != a[0]))),
    },
    Builtin {
        names: &["="],
        arity: Arity::AtLeast(2),
        call: |_e, name, a| compare(name, a, |o| o == Equal),
    },
    Builtin {
        names: &["<>", "!="],
        arity: Arity::AtLeast(2),
        call: |_e, name, a| {
            Ok({
                let first = number(name, 1, &a[0])?;
                let mut all = true;
                for (k, v) in a.iter().enumerate().skip(1) {
                    all &= number(name, k + 1, v)? != first;
                }
                Value::bool(all)
            })
        },
    },
    Builtin {
        names: &["<"],
        arity: Arity::AtLeast(2),
        call: |_e, name, a| compare(name, a, |o| o == Less),
    },
    Builtin {
        names: &["<="],
        arity: Arity::AtLeast(2),
        call: |_e, name, a| compare(name, a, |o| o != Greater),
    },
    Builtin {
        names: &[">"],
        arity: Arity::AtLeast(2),
        call: |_e, name, a| compare(name, a, |o| o == Greater),
    },
    Builtin {
        names: &[">="],
        arity: Arity::AtLeast(2),
        call: |_e, name, a| compare(name, a, |o| o != Less),
    },
    Builtin {
        names: &["not"],
        arity: Arity::Exactly(1),
        call: |_e, _name, a| Ok(Value::bool(!a[0].is_true())),
    },
    Builtin {
        names: &["+"],
        arity: Arity::AtLeast(2),
        call: |_e, name, a| arith(name, a, i64::checked_add, |x, y| x + y),
    },
    Builtin {
        names: &["-"],
        arity: Arity::AtLeast(2),
        call: |_e, name, a| arith(name, a, i64::checked_sub, |x, y| x - y),
    },
    Builtin {
        names: &["*"],
        arity: Arity::AtLeast(2),
        call: |_e, name, a| arith(name, a, i64::checked_mul, |x, y| x * y),
    },
    Builtin {
        names: &["/"],
        arity: Arity::AtLeast(2),
        call: |e, name, a| {
            // Integers divide as integers (truncating) only with
            // auto-float-dividend off, until a float comes.
            let mut acc = match &a[0] {
                Value::Int(i) if !e.settings.auto_float_dividend => Value::Int(*i),
                v => Value::Float(number(name, 1, v)?),
            };
            for (k, v) in a.iter().enumerate().skip(1) {
                let d = divisor("/", k + 1, v)?;
                if d == 0.0 {
                    return Err(divide_by_zero("/"));
                }
                acc = match (&acc, v) {
                    (Value::Int(x), Value::Int(y)) => Value::Int(x.wrapping_div(*y)),
                    (x, _) => Value::Float(number(name, k, x)? / d),
                };
            }
            Ok(acc)
        },
    },
    Builtin {
        names: &["set-auto-float-dividend"],
        arity: Arity::Exactly(1),
        call: |e, _name, a| Ok(swap(&mut e.settings.auto_float_dividend, &a[0])),
    },
    Builtin {
        names: &["get-auto-float-dividend"],
        arity: Arity::Exactly(0),
        call: |e, _name, _a| Ok(Value::bool(e.settings.auto_float_dividend)),
    },
    Builtin {
        names: &["div"],
        arity: Arity::AtLeast(2),
        call: |_e, name, a| {
            Ok({
                let mut acc = number(name, 1, &a[0])? as i64;
                for (k, v) in a.iter().enumerate().skip(1) {
                    let d = divisor("div", k + 1, v)? as i64;
                    if d == 0 {
                        return Err(divide_by_zero("div"));
                    }
                    acc = acc.wrapping_div(d);
                }
                Value::Int(acc)
            })
        },
    },
    Builtin {
        names: &["mod"],
        arity: Arity::Exactly(2),
        call: |_e, name, a| {
            Ok({
                match (&a[0], &a[1]) {
                    (Value::Int(x), Value::Int(y)) => {
                        if *y == 0 {
                            return Err(divide_by_zero("mod"));
                        }
                        Value::Int(x.wrapping_rem(*y))
                    }
                    (x, y) => {
                        let (x, y) = (num(name, x)?, num(name, y)?);
                        if y == 0.0 {
                            return Err(divide_by_zero("mod"));
                        }
                        Value::Float(x - (x / y).trunc() * y)
                    }
                }
            })
        },
    },
    Builtin {
        names: &["abs"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| {
            Ok(match &a.first() {
                Some(Value::Int(i)) => Value::Int(i.abs()),
                Some(v) => Value::Float(num(name, v)?.abs()),
                None => return Err(RuleError::new("ARGACCES4", "abs expects one argument")),
            })
        },
    },
    Builtin {
        names: &["min", "max"],
        arity: Arity::AtLeast(2),
        call: |_e, name, a| {
            Ok({
                let mut best = a[0].clone();
                num(name, &best)?;
                for v in &a[1..] {
                    let better = if name == "min" {
                        num(name, v)? < num(name, &best)?
                    } else {
                        num(name, v)? > num(name, &best)?
                    };
                    if better {
                        best = v.clone();
                    }
                }
                best
            })
        },
    },
    Builtin {
        names: &["integer"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| Ok(Value::Int(int(name, a.first().unwrap_or(&Value::Void))?)),
    },
    Builtin {
        names: &["float"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| Ok(Value::Float(num(name, a.first().unwrap_or(&Value::Void))?)),
    },
    Builtin {
        names: &["round"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| {
            Ok(Value::Int(
                num(name, a.first().unwrap_or(&Value::Void))?.round() as i64,
            ))
        },
    },
    Builtin {
        names: &["exp"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| {
            Ok(Value::Float(
                num(name, a.first().unwrap_or(&Value::Void))?.exp(),
            ))
        },
    },
    Builtin {
        names: &["**"],
        arity: Arity::Exactly(2),
        call: |_e, name, a| {
            let (x, y) = (num(name, &a[0])?, num(name, &a[1])?);
            // CLIPS refuses what C's pow has no real value for, and 0 ** 0.
            if (x == 0.0 && y <= 0.0) || (x < 0.0 && y.trunc() != y) {
                return Err(RuleError::new(
                    "EMATHFUN1",
                    format!("Domain error for {name} function."),
                ));
            }
            Ok(Value::Float(x.powf(y)))
        },
    },
    Builtin {
        names: &["pi"],
        arity: Arity::Exactly(0),
        call: |_e, _name, _a| Ok(Value::Float(std::f64::consts::PI)),
    },
    Builtin {
        // TRUE for an external address, which only C code makes.
        names: &["pointerp"],
        arity: Arity::Exactly(1),
        call: |_e, _name, _a| Ok(Value::bool(false)),
    },
    Builtin {
        names: &["numberp"],
        arity: Arity::Exactly(1),
        call: |_e, _name, a| Ok(Value::bool(a.first().is_some_and(Value::is_number))),
    },
    Builtin {
        names: &["lexemep"],
        arity: Arity::Exactly(1),
        call: |_e, _name, a| Ok(Value::bool(a.first().is_some_and(|v| v.lexeme().is_some()))),
    },
    Builtin {
        names: &["symbolp", "wordp"],
        arity: Arity::Exactly(1),
        call: |_e, _name, a| Ok(Value::bool(matches!(a.first(), Some(Value::Symbol(_))))),
    },
    Builtin {
        names: &["stringp"],
        arity: Arity::Exactly(1),
        call: |_e, _name, a| Ok(Value::bool(matches!(a.first(), Some(Value::Str(_))))),
    },
    Builtin {
        names: &["integerp"],
        arity: Arity::Exactly(1),
        call: |_e, _name, a| Ok(Value::bool(matches!(a.first(), Some(Value::Int(_))))),
    },
    Builtin {
        names: &["floatp"],
        arity: Arity::Exactly(1),
        call: |_e, _name, a| Ok(Value::bool(matches!(a.first(), Some(Value::Float(_))))),
    },
    Builtin {
        names: &["multifieldp"],
        arity: Arity::Exactly(1),
        call: |_e, _name, a| Ok(Value::bool(matches!(a.first(), Some(Value::Multi(_))))),
    },
    Builtin {
        names: &["evenp"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| {
            Ok(Value::bool(
                int(name, a.first().unwrap_or(&Value::Void))? % 2 == 0,
            ))
        },
    },
    Builtin {
        names: &["oddp"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| {
            Ok(Value::bool(
                int(name, a.first().unwrap_or(&Value::Void))? % 2 != 0,
            ))
        },
    },
    Builtin {
        names: &["type"],
        arity: Arity::Exactly(1),
        call: |_e, _name, a| Ok(Value::sym(a.first().map_or("VOID", Value::type_name))),
    },
    Builtin {
        names: &["nth$", "nth"],
        arity: Arity::Exactly(2),
        call: |_e, name, a| {
            Ok({
                let i = int(name, &a[0])?;
                // Out of range is nil in CLIPS 6.30, not an error (wine.clp relies on it).
                let items = a[1].fields();
                let at = usize::try_from(i).ok().and_then(|i| i.checked_sub(1));
                at.and_then(|i| items.get(i))
                    .cloned()
                    .unwrap_or_else(|| Value::sym("nil"))
            })
        },
    },
    Builtin {
        names: &["length$", "length"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| {
            Ok({
                match &a[0] {
                    Value::Multi(m) => Value::Int(m.len() as i64),
                    Value::Str(s) | Value::Symbol(s) => Value::Int(s.chars().count() as i64),
                    v => return Err(wrong(name, "a multifield or string", v)),
                }
            })
        },
    },
    Builtin {
        names: &["member$", "member"],
        arity: Arity::Exactly(2),
        call: |_e, _name, a| {
            Ok({
                let items = a[1].fields();
                match &a[0] {
                    Value::Multi(needle) => {
                        let n = needle.len();
                        let at = (0..=items.len().saturating_sub(n))
                            .find(|&i| n <= items.len() && items[i..i + n] == needle[..]);
                        match at {
                            Some(i) => Value::multi(vec![
                                Value::Int(i as i64 + 1),
                                Value::Int((i + n) as i64),
                            ]),
                            None => Value::bool(false),
                        }
                    }
                    v => match items.iter().position(|x| x == v) {
                        Some(i) => Value::Int(i as i64 + 1),
                        None => Value::bool(false),
                    },
                }
            })
        },
    },
    Builtin {
        names: &["create$", "mv-append"],
        arity: Arity::Own,
        call: |_e, _name, a| Ok(Value::multi(a.iter().flat_map(Value::fields).collect())),
    },
    Builtin {
        names: &["subseq$"],
        arity: Arity::Exactly(3),
        call: |_e, name, a| {
            Ok({
                let items = a[0].fields();
                let (from, to) = (int(name, &a[1])?.max(1) as usize, int(name, &a[2])?);
                let to = (to.max(0) as usize).min(items.len());
                Value::multi(if from > to {
                    Vec::new()
                } else {
                    items[from - 1..to].to_vec()
                })
            })
        },
    },
    Builtin {
        names: &["first$"],
        arity: Arity::Exactly(1),
        call: |_e, _name, a| {
            Ok(Value::multi(
                a.first()
                    .map(Value::fields)
                    .unwrap_or_default()
                    .into_iter()
                    .take(1)
                    .collect(),
            ))
        },
    },
    Builtin {
        names: &["rest$"],
        arity: Arity::Exactly(1),
        call: |_e, _name, a| {
            Ok(Value::multi(
                a.first()
                    .map(Value::fields)
                    .unwrap_or_default()
                    .into_iter()
                    .skip(1)
                    .collect(),
            ))
        },
    },
    Builtin {
        names: &["delete$"],
        arity: Arity::Exactly(3),
        call: |_e, name, a| {
            Ok({
                let mut items = a[0].fields();
                let range = index_range(name, &a[1], &a[2], items.len())?;
                items.drain(range);
                Value::multi(items)
            })
        },
    },
    // CLIPS 6.0's names, kept in 6.30 with their own argument order (the
    // index first) and their own messages.
    Builtin {
        names: &["mv-delete"],
        arity: Arity::Exactly(2),
        call: |_e, name, a| {
            let at = integer_arg(name, 1, &a[0])?;
            let mut items = multifield_arg(name, 2, &a[1])?;
            let index = Value::Int(at);
            let range = index_range(name, &index, &index, items.len())?;
            items.drain(range);
            Ok(Value::multi(items))
        },
    },
    Builtin {
        names: &["mv-subseq"],
        arity: Arity::Exactly(3),
        call: |_e, name, a| {
            let (from, to) = (integer_arg(name, 1, &a[0])?, integer_arg(name, 2, &a[1])?);
            if to < 1 || to < from {
                return Ok(Value::multi(Vec::new()));
            }
            let items = multifield_arg(name, 3, &a[2])?;
            // Out of range is an empty multifield, and a range past either
            // end is cut to the multifield.
            if from > items.len() as i64 {
                return Ok(Value::multi(Vec::new()));
            }
            let (from, to) = (from.max(1) as usize, (to as usize).min(items.len()));
            Ok(Value::multi(items[from - 1..to].to_vec()))
        },
    },
    Builtin {
        names: &["mv-replace"],
        arity: Arity::Exactly(3),
        call: |_e, name, a| {
            let at = integer_arg(name, 1, &a[0])?;
            let mut items = multifield_arg(name, 2, &a[1])?;
            let index = Value::Int(at);
            let range = index_range(name, &index, &index, items.len())?;
            items.splice(range, a[2].fields());
            Ok(Value::multi(items))
        },
    },
    Builtin {
        names: &["insert$"],
        arity: Arity::AtLeast(3),
        call: |_e, name, a| {
            Ok({
                let mut items = a[0].fields();
                let at = int(name, &a[1])? as usize;
                if at < 1 || at > items.len() + 1 {
                    return Err(RuleError::new(
                        "MULTIFUN1",
                        format!("Multifield index {at} out of range in function insert$"),
                    ));
                }
                let new: Vec<Value> = a[2..].iter().flat_map(Value::fields).collect();
                items.splice(at - 1..at - 1, new);
                Value::multi(items)
            })
        },
    },
    Builtin {
        names: &["replace$"],
        arity: Arity::AtLeast(4),
        call: |_e, name, a| {
            Ok({
                let mut items = a[0].fields();
                let range = index_range(name, &a[1], &a[2], items.len())?;
                let new: Vec<Value> = a[3..].iter().flat_map(Value::fields).collect();
                items.splice(range, new);
                Value::multi(items)
            })
        },
    },
    Builtin {
        names: &["subsetp"],
        arity: Arity::Exactly(2),
        call: |_e, _name, a| {
            Ok({
                let big = a[1].fields();
                Value::bool(a[0].fields().iter().all(|v| big.contains(v)))
            })
        },
    },
    Builtin {
        names: &["implode$", "str-implode"],
        arity: Arity::Exactly(1),
        call: |_e, _name, a| {
            Ok({
                let items = a[0].fields();
                Value::string(
                    &items
                        .iter()
                        .map(|v| v.written().to_string())
                        .collect::<Vec<_>>()
                        .join(" "),
                )
            })
        },
    },
    Builtin {
        names: &["explode$", "str-explode"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| {
            Ok({
                let s = text(name, &a[0])?;
                let fields = crate::rules::lexer::explode(&s, super::actions::MAX_MULTIFIELD)?;
                Value::multi(fields)
            })
        },
    },
    Builtin {
        names: &["str-cat", "sym-cat"],
        arity: Arity::AtLeast(1),
        call: |_e, name, a| {
            Ok({
                let mut s = String::new();
                for (k, v) in a.iter().enumerate() {
                    if let Value::Multi(_) | Value::Void = v {
                        return Err(RuleError::new(
                            "ARGACCES5",
                            format!(
                                "Function {name} expected argument #{} to be of type string, \
                                 instance name, symbol, float, or integer",
                                k + 1
                            ),
                        ));
                    }
                    match v {
                        // An instance name's text is its name, brackets aside.
                        Value::Instance(n) => s.push_str(n),
                        v => s.push_str(&v.display().to_string()),
                    }
                }
                if name == "str-cat" {
                    Value::string(&s)
                } else {
                    Value::sym(&s)
                }
            })
        },
    },
    Builtin {
        names: &["lowcase", "upcase"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| {
            Ok({
                let s = text(name, &a[0])?;
                // ASCII letters only: CLIPS changes case byte by byte in the C
                // locale, so `ñ` stays `ñ` in Latin-1 and in UTF-8 alike.
                let s = if name == "lowcase" {
                    s.to_ascii_lowercase()
                } else {
                    s.to_ascii_uppercase()
                };
                match &a[0] {
                    Value::Str(_) => Value::string(&s),
                    Value::Instance(_) => Value::Instance(s.into()),
                    _ => Value::sym(&s),
                }
            })
        },
    },
    Builtin {
        names: &["str-length"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| {
            Ok(Value::Int(
                text(name, a.first().unwrap_or(&Value::Void))?
                    .chars()
                    .count() as i64,
            ))
        },
    },
    Builtin {
        names: &["str-index"],
        arity: Arity::Exactly(2),
        call: |_e, name, a| {
            Ok({
                let (needle, hay) = (text(name, &a[0])?, text(name, &a[1])?);
                match hay.find(&needle) {
                    Some(i) => Value::Int(hay[..i].chars().count() as i64 + 1),
                    None => Value::bool(false),
                }
            })
        },
    },
    Builtin {
        names: &["sub-string"],
        arity: Arity::Exactly(3),
        call: |_e, name, a| {
            Ok({
                let (from, to) = (int(name, &a[0])?, int(name, &a[1])?);
                let s: Vec<char> = text(name, &a[2])?.chars().collect();
                let from = from.max(1) as usize;
                let to = (to.max(0) as usize).min(s.len());
                Value::string(&if from > to {
                    String::new()
                } else {
                    s[from - 1..to].iter().collect()
                })
            })
        },
    },
    Builtin {
        names: &["str-compare"],
        arity: Arity::Between(2, 3),
        call: |_e, name, a| {
            let (x, y) = (text(name, &a[0])?, text(name, &a[1])?);
            // A third argument compares at most that many bytes, as strncmp does
            // (a negative one, cast to C's size_t, is no limit).
            let limit = match a.get(2) {
                None => usize::MAX,
                Some(Value::Int(n)) => usize::try_from(*n).unwrap_or(usize::MAX),
                Some(_) => return Err(expected(name, 3, "integer")),
            };
            let (x, y) = (x.as_bytes(), y.as_bytes());
            let (x, y) = (&x[..x.len().min(limit)], &y[..y.len().min(limit)]);
            Ok(Value::Int(match x.cmp(y) {
                Less => -1,
                Equal => 0,
                Greater => 1,
            }))
        },
    },
    Builtin {
        names: &["string-to-field"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| {
            Ok({
                let s = text(name, a.first().unwrap_or(&Value::Void))?;
                read_token(&s).0
            })
        },
    },
    Builtin {
        names: &["integer-to-string"],
        arity: Arity::Own,
        call: |_e, name, a| {
            Ok(Value::string(
                &int(name, a.first().unwrap_or(&Value::Void))?.to_string(),
            ))
        },
    },
    Builtin {
        names: &["fact-index"],
        arity: Arity::Own,
        call: |_e, name, a| {
            Ok(match a.first() {
                Some(Value::Fact(id)) => Value::Int(*id as i64),
                Some(v) => return Err(wrong(name, "a fact address", v)),
                None => {
                    return Err(RuleError::new(
                        "ARGACCES4",
                        "fact-index expects one argument",
                    ))
                }
            })
        },
    },
    Builtin {
        names: &["fact-existp"],
        arity: Arity::Exactly(1),
        call: |e, name, a| {
            Ok(match fact_index(e, name, &a[0])? {
                Some(id) => Value::bool(e.facts.contains(id)),
                None => Value::bool(false),
            })
        },
    },
    Builtin {
        names: &["retract"],
        arity: Arity::AtLeast(1),
        call: |e, _name, a| e.retract_values(a.to_vec()),
    },
    Builtin {
        names: &["watch", "unwatch"],
        arity: Arity::AtLeast(1),
        call: |e, name, a| {
            // Only the items that watch some constructs take their names.
            let item = text(name, &a[0])?;
            if a.len() > 1
                && matches!(
                    item.as_str(),
                    "compilations" | "statistics" | "focus" | "all"
                )
            {
                return Err(RuleError::new(
                    "ARGACCES4",
                    format!("Function {name} expected exactly 1 argument(s)"),
                ));
            }
            e.set_watch(name == "watch", &item)?;
            Ok(Value::Void)
        },
    },
    Builtin {
        names: &["printout"],
        arity: Arity::AtLeast(1),
        call: |e, name, a| {
            Ok({
                let router = logical_name(name, Some(&a[0]))?;
                let mut out = String::new();
                for v in &a[1..] {
                    printed(&mut out, v);
                }
                e.router.route(&router, &out)?;
                Value::Void
            })
        },
    },
    Builtin {
        names: &["format"],
        arity: Arity::AtLeast(2),
        call: |e, name, a| {
            let router = logical_name(name, Some(&a[0]))?;
            let router = if router == "t" {
                "stdout".into()
            } else {
                router
            };
            if router != "nil" {
                e.router.check(&router)?;
            }
            let Value::Str(control) = &a[1] else {
                return Err(expected(name, 2, "string"));
            };
            let s = match format(control, &a[2..])? {
                Ok(s) => s,
                Err(error) => {
                    e.complain(error)?;
                    return Ok(Value::string(""));
                }
            };
            if router != "nil" {
                e.router.route(&router, &s)?;
            }
            Ok(Value::string(&s))
        },
    },
    Builtin {
        names: &["read"],
        arity: Arity::Between(0, 1),
        call: |e, name, a| {
            let from = logical_name(name, a.first())?;
            let source = e.router.source(&from)?;
            Ok(e.router.read_value(source))
        },
    },
    Builtin {
        names: &["readline"],
        arity: Arity::Between(0, 1),
        call: |e, name, a| {
            let from = logical_name(name, a.first())?;
            let source = e.router.source(&from)?;
            Ok(match e.router.read_rest_of_line(source) {
                Some(line) => Value::string(&line),
                None => Value::sym("EOF"),
            })
        },
    },
    Builtin {
        names: &["get-char"],
        arity: Arity::Between(0, 1),
        call: |e, name, a| {
            let from = logical_name(name, a.first())?;
            let source = e.router.source(&from)?;
            Ok(Value::Int(e.router.read_char(source)))
        },
    },
    Builtin {
        names: &["open"],
        arity: Arity::Between(2, 3),
        call: |e, name, a| {
            let path = match &a[0] {
                Value::Symbol(s) | Value::Str(s) => s.to_string(),
                _ => return Err(expected(name, 1, "symbol or string")),
            };
            let router = logical_name(name, Some(&a[1]))?;
            if router == "t" {
                return Err(illegal_logical_name(name));
            }
            let mode = match a.get(2) {
                None => "r".to_string(),
                Some(Value::Str(m)) => m.to_string(),
                Some(_) => return Err(expected(name, 3, "string")),
            };
            let (write, append) = match mode.as_str() {
                "r" | "rb" => (false, false),
                "w" | "wb" => (true, false),
                "a" | "ab" => (true, true),
                _ => {
                    return Err(expected(
                        name,
                        3,
                        "string with value \"r\", \"w\", \"a\", \"rb\", \"wb\", or \"ab\"",
                    ))
                }
            };
            if e.router.in_use(&router) {
                return Err(RuleError::new(
                    "IOFUN2",
                    format!("Logical name {router} already in use."),
                ));
            }
            if !write {
                // A file that is not there is FALSE, as in CLIPS; one the
                // sandbox refuses stops the run with the reason.
                return match e.router.io.read_file(&path) {
                    Ok(text) => {
                        e.router.opened_for_reading(router, text)?;
                        Ok(Value::bool(true))
                    }
                    Err(why) if why.kind() == std::io::ErrorKind::NotFound => {
                        Ok(Value::bool(false))
                    }
                    Err(why) => Err(RuleError::new("", format!("open {path}: {why}"))),
                };
            }
            let full = output_path(e, name, &path)?;
            match e.router.io.open(&full, &router, append) {
                Ok(()) => {
                    e.router.opened(router);
                    Ok(Value::bool(true))
                }
                Err(why) if why.kind() == std::io::ErrorKind::NotFound => Ok(Value::bool(false)),
                Err(why) => Err(RuleError::new("", format!("open {path}: {why}"))),
            }
        },
    },
    Builtin {
        names: &["remove"],
        arity: Arity::Exactly(1),
        call: remove_or_rename,
    },
    Builtin {
        names: &["rename"],
        arity: Arity::Exactly(2),
        call: remove_or_rename,
    },
    Builtin {
        names: &["mem-used", "mem-requests"],
        arity: Arity::Exactly(0),
        call: |e, name, _a| {
            // An estimate, not CLIPS's allocator count: the live facts and
            // their fields, at 64 and 16 bytes (one request each).
            let facts = e.facts.len() as u64;
            let fields = e.facts.fields_held();
            let n = if name == "mem-used" {
                64 * facts + 16 * fields
            } else {
                facts + fields
            };
            Ok(Value::Int(i64::try_from(n).unwrap_or(i64::MAX)))
        },
    },
    Builtin {
        names: &["release-mem"],
        arity: Arity::Exactly(0),
        // Memory goes back as values are dropped: nothing is held to release.
        call: |_e, _name, _a| Ok(Value::Int(0)),
    },
    Builtin {
        names: &["conserve-mem"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| match a[0].lexeme() {
            Some("on" | "off") if matches!(a[0], Value::Symbol(_)) => Ok(Value::Void),
            _ => Err(expected(name, 1, "symbol with value on or off")),
        },
    },
    Builtin {
        names: &["check-syntax"],
        arity: Arity::Exactly(1),
        call: |e, name, a| {
            let source = text(name, &a[0])?;
            Ok(e.check_syntax(&source))
        },
    },
    Builtin {
        names: &["save-facts"],
        arity: Arity::AtLeast(1),
        call: |e, name, a| {
            let path = lexeme(name, 1, &a[0])?;
            // `local` and `visible` differ only across modules; the templates
            // named after them choose the facts.
            let scope = match a.get(1) {
                None => "local",
                Some(Value::Symbol(s)) if matches!(&**s, "local" | "visible") => s,
                Some(Value::Symbol(_)) => {
                    let words = "symbol with value local or visible";
                    return Err(expected(name, 2, words));
                }
                Some(_) => return Err(expected(name, 2, "symbol")),
            };
            let mut only = Vec::new();
            for (k, v) in a.iter().enumerate().skip(2) {
                let template = v.lexeme().and_then(|t| e.templates.get(t));
                let current = e.templates.current;
                match template {
                    Some(t) if scope == "visible" || e.templates.list[t].module == current => {
                        only.push(e.templates.list[t].name.clone());
                    }
                    _ => {
                        let words = format!("{scope} deftemplate name");
                        return Err(expected(name, k + 1, &words));
                    }
                }
            }
            let mut out = String::new();
            for fact in e.facts.values() {
                let template = &e.templates.list[fact.template].name;
                if only.is_empty() || only.iter().any(|t| **t == **template) {
                    out += &e.fact_text(fact);
                    out.push('\n');
                }
            }
            write_whole_file(e, name, &path, &out)
        },
    },
    Builtin {
        names: &["close"],
        arity: Arity::Between(0, 1),
        call: |e, name, a| {
            Ok({
                let routers = match a.first() {
                    Some(r) => vec![logical_name(name, Some(r))?],
                    None => e.router.open_names(),
                };
                let mut any = false;
                for r in routers {
                    any |= e.router.close(&r);
                }
                Value::bool(any)
            })
        },
    },
    Builtin {
        names: &["halt"],
        arity: Arity::Exactly(0),
        call: |e, _name, _a| {
            Ok({
                e.halted = true;
                Value::Void
            })
        },
    },
    Builtin {
        names: &["return"],
        arity: Arity::Own,
        call: |e, _name, a| {
            Ok({
                e.returning = Some(a.first().cloned().unwrap_or(Value::Void));
                // Outside a deffunction, `return` ends the rule and its module's focus.
                if e.depth == 0 {
                    e.focus.returned = true;
                }
                Value::Void
            })
        },
    },
    Builtin {
        names: &["break"],
        arity: Arity::Own,
        call: |e, _name, _a| {
            Ok({
                e.returning = Some(Value::Void);
                Value::Void
            })
        },
    },
    Builtin {
        names: &["focus"],
        arity: Arity::AtLeast(1),
        call: |e, name, a| {
            Ok({
                let modules = a
                    .iter()
                    .map(|m| e.find_module(&text(name, m)?))
                    .collect::<Result<Vec<_>>>()?;
                // (focus A B) leaves A on top.
                for &m in modules.iter().rev() {
                    e.focus_on(m);
                }
                Value::bool(true)
            })
        },
    },
    Builtin {
        names: &["pop-focus"],
        arity: Arity::Exactly(0),
        call: |e, _name, _a| {
            Ok(match e.pop_focus() {
                Some(m) => e.module_symbol(m),
                None => Value::bool(false),
            })
        },
    },
    Builtin {
        names: &["clear-focus-stack"],
        arity: Arity::Exactly(0),
        call: |e, _name, _a| {
            Ok({
                e.clear_focus();
                Value::Void
            })
        },
    },
    Builtin {
        names: &["list-focus-stack"],
        arity: Arity::Exactly(0),
        call: |e, _name, _a| {
            Ok({
                let names: Vec<String> = e
                    .focus
                    .top_first()
                    .map(|m| format!("{}\n", e.templates.modules[m].name))
                    .collect();
                e.router.io.write("wdisplay", &names.concat());
                Value::Void
            })
        },
    },
    Builtin {
        names: &["get-focus-stack"],
        arity: Arity::Exactly(0),
        call: |e, _name, _a| {
            Ok(Value::multi(
                e.focus.top_first().map(|m| e.module_symbol(m)).collect(),
            ))
        },
    },
    Builtin {
        names: &["get-focus"],
        arity: Arity::Exactly(0),
        call: |e, _name, _a| {
            Ok(match e.focus.top() {
                Some(m) => e.module_symbol(m),
                None => Value::bool(false),
            })
        },
    },
    Builtin {
        names: &["get-current-module"],
        arity: Arity::Exactly(0),
        call: |e, _name, _a| Ok(e.module_symbol(e.templates.current)),
    },
    Builtin {
        names: &["set-current-module"],
        arity: Arity::Exactly(1),
        call: |e, name, a| {
            Ok({
                let old = e.module_symbol(e.templates.current);
                e.templates.current = e.find_module(&text(name, &a[0])?)?;
                old
            })
        },
    },
    Builtin {
        names: &["set-fact-duplication"],
        arity: Arity::Exactly(1),
        call: |e, _name, a| {
            let on = a.first().cloned().unwrap_or(Value::bool(false));
            Ok(swap(&mut e.fact_duplication, &on))
        },
    },
    Builtin {
        names: &["get-fact-duplication"],
        arity: Arity::Exactly(0),
        call: |e, _name, _a| Ok(Value::bool(e.fact_duplication)),
    },
    Builtin {
        names: &["set-reset-globals"],
        arity: Arity::Exactly(1),
        call: |e, _name, a| Ok(swap(&mut e.reset_globals, &a[0])),
    },
    Builtin {
        names: &["get-reset-globals"],
        arity: Arity::Exactly(0),
        call: |e, _name, _a| Ok(Value::bool(e.reset_globals)),
    },
    Builtin {
        names: &["set-static-constraint-checking"],
        arity: Arity::Exactly(1),
        call: |e, _name, a| Ok(swap(&mut e.settings.static_checks, &a[0])),
    },
    Builtin {
        names: &["get-static-constraint-checking"],
        arity: Arity::Exactly(0),
        call: |e, _name, _a| Ok(Value::bool(e.settings.static_checks)),
    },
    Builtin {
        names: &["set-dynamic-constraint-checking"],
        arity: Arity::Exactly(1),
        call: |e, _name, a| Ok(swap(&mut e.settings.dynamic_checks, &a[0])),
    },
    Builtin {
        names: &["get-dynamic-constraint-checking"],
        arity: Arity::Exactly(0),
        call: |e, _name, _a| Ok(Value::bool(e.settings.dynamic_checks)),
    },
    Builtin {
        names: &["set-sequence-operator-recognition"],
        arity: Arity::Exactly(1),
        call: |e, _name, a| Ok(swap(&mut e.settings.sequence_operators, &a[0])),
    },
    Builtin {
        names: &["get-sequence-operator-recognition"],
        arity: Arity::Exactly(0),
        call: |e, _name, _a| Ok(Value::bool(e.settings.sequence_operators)),
    },
    Builtin {
        names: &["progn"],
        arity: Arity::Own,
        call: |_e, _name, a| Ok(a.last().cloned().unwrap_or(Value::bool(false))),
    },
    Builtin {
        names: &["void"],
        arity: Arity::Own,
        call: |_e, _name, _a| Ok(Value::Void),
    },
    Builtin {
        names: &["gensym", "gensym*"],
        arity: Arity::Exactly(0),
        call: |e, _name, _a| {
            Ok({
                e.next_gensym += 1;
                Value::sym(&format!("gen{}", e.next_gensym))
            })
        },
    },
    Builtin {
        names: &["seed"],
        arity: Arity::Exactly(1),
        // CLIPS's genseed: srand((unsigned) (int) n).
        call: |e, name, a| {
            e.rng = ClibRand::seeded(int(name, &a[0])? as i32 as u32);
            Ok(Value::Void)
        },
    },
    Builtin {
        names: &["random"],
        arity: Arity::Between(0, 2),
        // CLIPS's RandomFunction: rand(), or begin + rand() % (end - begin + 1).
        call: |e, name, a| {
            let rv = i64::from(e.rng.rand());
            Ok(Value::Int(match a {
                [] => rv,
                [begin, end] => {
                    let integer = |k: usize, v: &Value| match v {
                        Value::Int(i) => Ok(i128::from(*i)),
                        _ => Err(RuleError::new(
                            "ARGACCES5",
                            format!("Function {name} expected argument #{k} to be of type integer"),
                        )),
                    };
                    let (begin, end) = (integer(1, begin)?, integer(2, end)?);
                    if end < begin {
                        return Err(RuleError::new(
                            "MISCFUN3",
                            "Function random expected argument #1 to be less than argument #2",
                        ));
                    }
                    (begin + i128::from(rv) % (end - begin + 1)) as i64
                }
                _ => {
                    return Err(RuleError::new(
                        "MISCFUN2",
                        "Function random expected either 0 or 2 arguments",
                    ))
                }
            }))
        },
    },
    Builtin {
        names: &["time"],
        arity: Arity::Exactly(0),
        call: |_e, _name, _a| Ok(Value::Float(0.0)),
    },
    Builtin {
        // Known, so that a program calling it is read as CLIPS reads it, but
        // never run: asmplan starts no other program.
        names: &["system"],
        arity: Arity::AtLeast(1),
        call: |_e, name, _a| {
            Err(RuleError::new(
                "",
                format!("{name}: asmplan does not run shell commands"),
            ))
        },
    },
    Builtin {
        names: &["clear"],
        arity: Arity::Exactly(0),
        call: |e, _name, _a| {
            // Not while a rule, a deffunction or a generic runs, nor from a
            // pattern's test: what runs would be deleted under it.
            if e.evaluation_depth > 0 || e.matching {
                e.complain(RuleError::new(
                    "CONSTRCT1",
                    "Some constructs are still in use. Clear cannot continue.",
                ))?;
            } else {
                e.clear()?;
            }
            Ok(Value::Void)
        },
    },
    Builtin {
        names: &["reset"],
        arity: Arity::Exactly(0),
        call: |e, _name, _a| {
            Ok({
                e.reset()?;
                Value::Void
            })
        },
    },
    Builtin {
        names: &["run"],
        arity: Arity::Between(0, 1),
        call: |e, name, a| {
            Ok({
                // CLIPS's run returns nothing (it is declared void).
                let limit = a.first().map(|v| int(name, v)).transpose()?;
                e.run(limit)?;
                Value::Void
            })
        },
    },
    Builtin {
        names: &["facts"],
        arity: Arity::Between(0, 4),
        call: |e, _name, a| {
            e.facts_command(a)?;
            Ok(Value::Void)
        },
    },
    Builtin {
        // The partial matches that logically support a fact, one a line.
        names: &["dependencies"],
        arity: Arity::Exactly(1),
        call: |e, name, a| {
            let fact = supported_fact(e, name, &a[0])?;
            let lines: Vec<String> = e
                .support
                .supports_of(fact)
                .iter()
                .map(|&t| e.basis_text(t))
                .collect();
            let text = if lines.is_empty() {
                "None\n".to_string()
            } else {
                lines.iter().map(|l| format!("{l}\n")).collect()
            };
            e.router.io.write("wdisplay", &text);
            Ok(Value::Void)
        },
    },
    Builtin {
        // The facts that a fact logically supports, in fact-list order.
        names: &["dependents"],
        arity: Arity::Exactly(1),
        call: |e, name, a| {
            let fact = supported_fact(e, name, &a[0])?;
            let dependents: Vec<String> = e
                .facts
                .values()
                .filter(|f| {
                    e.support
                        .supports_of(f.id)
                        .iter()
                        .any(|&t| e.net.basis(t).contains(&Some(fact)))
                })
                .map(|f| format!("f-{}", f.id))
                .collect();
            let text = if dependents.is_empty() {
                "None\n".to_string()
            } else {
                format!("{}\n", dependents.join(","))
            };
            e.router.io.write("wdisplay", &text);
            Ok(Value::Void)
        },
    },
    Builtin {
        names: &["ppfact"],
        arity: Arity::Between(1, 3),
        call: |e, name, a| {
            let fact = fact_argument(e, name, &a[0], "fact-address or fact-index")?;
            let router = logical_name(name, a.get(1))?;
            let skip_defaults = a.get(2).is_some_and(Value::is_true);
            let text = e.pretty_fact(fact, skip_defaults);
            e.router.route(&router, &format!("{text}\n"))?;
            Ok(Value::Void)
        },
    },
    Builtin {
        names: &["agenda"],
        arity: Arity::Between(0, 1),
        call: |e, name, a| {
            // A module's agenda (the current one's by default), or every
            // module's under `*`; nothing at all when there is none.
            let lists: Vec<(usize, Vec<String>)> = module_scope(e, name, a.first())?
                .into_iter()
                .map(|m| {
                    let lines = e.agenda.of(m).map(|(k, act)| {
                        format!(
                            "{:<6} {}: {}",
                            k.0,
                            e.rules[act.rule].name,
                            e.basis_text(act.token)
                        )
                    });
                    (m, lines.collect())
                })
                .collect();
            let text = listing(
                e,
                a.first().is_some_and(is_star),
                lists,
                "activation",
                "activations",
            );
            e.router.route("t", &text)?;
            Ok(Value::Void)
        },
    },
    Builtin {
        names: &["symbol-to-instance-name"],
        arity: Arity::Exactly(1),
        call: |_e, name, _a| {
            Err(RuleError::new(
                "",
                format!("function {name} is outside asmplan's CLIPS subset"),
            ))
        },
    },
    Builtin {
        names: &["set-strategy"],
        arity: Arity::Exactly(1),
        call: |e, _name, a| {
            let old = e.agenda.strategy();
            match a[0].lexeme().and_then(Strategy::parse) {
                Some(strategy) => e.set_strategy(strategy),
                None => {
                    return Err(RuleError::new(
                        "ARGACCES5",
                        "Function set-strategy expected argument #1 to be of type symbol with value depth, breadth, lex, mea, complexity, simplicity, or random",
                    ))
                }
            }
            Ok(Value::sym(old.as_str()))
        },
    },
    Builtin {
        names: &["matches"],
        arity: Arity::Between(1, 2),
        call: |e, name, a| {
            let Value::Symbol(rule) = &a[0] else {
                return Err(expected(name, 1, "symbol"));
            };
            let detail = match a.get(1) {
                None => Detail::Verbose,
                Some(v) => v.lexeme().and_then(Detail::parse).ok_or_else(|| {
                    RuleError::new(
                        "ARGACCES5",
                        format!("Function {name} expected argument #2 to be of type symbol with value verbose, succinct, or terse"),
                    )
                })?,
            };
            e.matches(rule, detail)
        },
    },
    Builtin {
        names: &["refresh"],
        arity: Arity::Exactly(1),
        call: |e, name, a| {
            let Value::Symbol(rule) = &a[0] else {
                return Err(expected(name, 1, "symbol"));
            };
            e.refresh(rule)?;
            Ok(Value::Void)
        },
    },
    Builtin {
        names: &["get-strategy"],
        arity: Arity::Exactly(0),
        call: |e, _name, _a| Ok(Value::sym(e.agenda.strategy().as_str())),
    },
    Builtin {
        names: &["cos"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| math(name, &a[0], |x| x.cos(), |_| None),
    },
    Builtin {
        names: &["sin"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| math(name, &a[0], |x| x.sin(), |_| None),
    },
    Builtin {
        names: &["tan"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| {
            math(
                name,
                &a[0],
                |x| x.sin() / x.cos(),
                |x| singular(near_zero(x.cos())),
            )
        },
    },
    Builtin {
        names: &["sec"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| {
            math(
                name,
                &a[0],
                |x| 1.0 / x.cos(),
                |x| singular(near_zero(x.cos())),
            )
        },
    },
    Builtin {
        names: &["csc"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| {
            math(
                name,
                &a[0],
                |x| 1.0 / x.sin(),
                |x| singular(near_zero(x.sin())),
            )
        },
    },
    Builtin {
        names: &["cot"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| {
            math(
                name,
                &a[0],
                |x| x.cos() / x.sin(),
                |x| singular(near_zero(x.sin())),
            )
        },
    },
    Builtin {
        names: &["acos"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| math(name, &a[0], |x| x.acos(), |x| domain(x.abs() > 1.0)),
    },
    Builtin {
        names: &["asin"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| math(name, &a[0], |x| x.asin(), |x| domain(x.abs() > 1.0)),
    },
    Builtin {
        names: &["atan"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| math(name, &a[0], |x| x.atan(), |_| None),
    },
    Builtin {
        names: &["asec"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| math(name, &a[0], |x| (1.0 / x).acos(), |x| domain(x.abs() < 1.0)),
    },
    Builtin {
        names: &["acsc"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| math(name, &a[0], |x| (1.0 / x).asin(), |x| domain(x.abs() < 1.0)),
    },
    Builtin {
        names: &["acot"],
        arity: Arity::Exactly(1),
        // CLIPS takes acot of (nearly) zero as pi/2.
        call: |_e, name, a| {
            let f = |x: f64| {
                if x.abs() <= 1e-25 {
                    std::f64::consts::FRAC_PI_2
                } else {
                    (1.0 / x).atan()
                }
            };
            math(name, &a[0], f, |_| None)
        },
    },
    Builtin {
        names: &["cosh"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| math(name, &a[0], |x| x.cosh(), |_| None),
    },
    Builtin {
        names: &["sinh"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| math(name, &a[0], |x| x.sinh(), |_| None),
    },
    Builtin {
        names: &["tanh"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| math(name, &a[0], |x| x.tanh(), |_| None),
    },
    Builtin {
        names: &["sech"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| math(name, &a[0], |x| 1.0 / x.cosh(), |_| None),
    },
    Builtin {
        names: &["csch"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| math(name, &a[0], |x| 1.0 / x.sinh(), hyperbolic_pole),
    },
    Builtin {
        names: &["coth"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| math(name, &a[0], |x| 1.0 / x.tanh(), hyperbolic_pole),
    },
    Builtin {
        names: &["acosh"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| math(name, &a[0], |x| x.acosh(), |x| domain(x < 1.0)),
    },
    Builtin {
        names: &["asinh"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| math(name, &a[0], |x| x.asinh(), |_| None),
    },
    Builtin {
        names: &["atanh"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| math(name, &a[0], |x| x.atanh(), |x| domain(x.abs() >= 1.0)),
    },
    Builtin {
        names: &["asech"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| {
            math(
                name,
                &a[0],
                |x| (1.0 / x).acosh(),
                |x| domain(x <= 0.0 || x > 1.0),
            )
        },
    },
    Builtin {
        names: &["acsch"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| math(name, &a[0], |x| (1.0 / x).asinh(), |x| domain(x == 0.0)),
    },
    Builtin {
        names: &["acoth"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| {
            math(
                name,
                &a[0],
                |x| (1.0 / x).atanh(),
                |x| domain(x.abs() <= 1.0),
            )
        },
    },
    Builtin {
        names: &["sqrt"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| math(name, &a[0], |x| x.sqrt(), |x| domain(x < 0.0)),
    },
    Builtin {
        names: &["log"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| {
            math(
                name,
                &a[0],
                |x| x.ln(),
                |x| domain(x < 0.0).or(overflow(x == 0.0)),
            )
        },
    },
    Builtin {
        names: &["log10"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| {
            math(
                name,
                &a[0],
                |x| x.log10(),
                |x| domain(x < 0.0).or(overflow(x == 0.0)),
            )
        },
    },
    Builtin {
        names: &["deg-rad"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| math(name, &a[0], |x| x.to_radians(), |_| None),
    },
    Builtin {
        names: &["rad-deg"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| math(name, &a[0], |x| x.to_degrees(), |_| None),
    },
    Builtin {
        names: &["deg-grad"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| math(name, &a[0], |x| x / 0.9, |_| None),
    },
    Builtin {
        names: &["grad-deg"],
        arity: Arity::Exactly(1),
        call: |_e, name, a| math(name, &a[0], |x| x * 0.9, |_| None),
    },
    Builtin {
        names: &["fact-relation"],
        arity: Arity::Exactly(1),
        call: |e, name, a| {
            // A fact that is gone has no relation, and no complaint.
            let fact = fact_index(e, name, &a[0])?.and_then(|id| e.facts.get(id));
            Ok(match fact {
                Some(fact) => Value::sym(&e.templates.list[fact.template].name),
                None => Value::bool(false),
            })
        },
    },
    Builtin {
        names: &["fact-slot-names"],
        arity: Arity::Exactly(1),
        call: |e, name, a| {
            let Some(fact) = live_fact(e, name, &a[0])? else {
                return Ok(Value::bool(false));
            };
            let slots = &e.templates.list[e.facts.get(fact).expect("live").template].slots;
            Ok(Value::multi(
                slots.iter().map(|s| Value::sym(&s.name)).collect(),
            ))
        },
    },
    Builtin {
        names: &["fact-slot-value"],
        arity: Arity::Exactly(2),
        call: |e, name, a| {
            let Some(id) = live_fact(e, name, &a[0])? else {
                return Ok(Value::bool(false));
            };
            let slot = text(name, &a[1])?;
            let fact = e.facts.get(id).expect("live");
            let template = &e.templates.list[fact.template];
            let k = template.slot_named(&slot)?;
            Ok(fact.fields[k].clone())
        },
    },
    Builtin {
        names: &["get-fact-list"],
        arity: Arity::Between(0, 1),
        call: |e, _name, _a| {
            Ok(Value::multi(
                e.facts.ids().into_iter().map(Value::Fact).collect(),
            ))
        },
    },
    Builtin {
        names: &["setgen"],
        arity: Arity::Exactly(1),
        call: |e, name, a| {
            let n = int(name, &a[0])?;
            if n < 1 {
                return Err(expected(name, 1, "number (greater than or equal to 1)"));
            }
            // gensym adds one before it names a symbol.
            e.next_gensym = n as u64 - 1;
            Ok(Value::Int(n))
        },
    },
    Builtin {
        names: &["assert-string"],
        arity: Arity::Exactly(1),
        call: |e, name, a| {
            let Value::Str(fact) = &a[0] else {
                return Err(expected(name, 1, "string"));
            };
            // The string is read as the pattern of an `assert`, as CLIPS reads it.
            let text = format!("(assert {fact})");
            let form = crate::rules::lexer::Reader::new(&text)
                .next_form()?
                .ok_or_else(|| RuleError::new("", "assert-string: an empty fact"))?;
            e.eval_top(&form)
        },
    },
    Builtin {
        names: &["load-facts"],
        arity: Arity::Exactly(1),
        call: |e, name, a| {
            let path = lexeme(name, 1, &a[0])?;
            let facts = match e.router.io.read_file(&path) {
                Ok(facts) => facts,
                Err(why) => {
                    let error = super::unreadable(name, &path, &why);
                    if error.is_recoverable() {
                        e.complain(error)?;
                        return Ok(Value::bool(false));
                    }
                    return Err(error);
                }
            };
            // The file is a list of facts; one assert of all of them asserts them in order.
            let text = format!("(assert {facts}\n)");
            let mut reader = crate::rules::lexer::Reader::new(&text);
            if let Some(form) = reader.next_form()? {
                if form.list().is_some_and(|items| items.len() > 1) {
                    e.eval_top(&form)?;
                }
            }
            Ok(Value::bool(true))
        },
    },
    Builtin {
        names: &["fetch"],
        arity: Arity::Exactly(1),
        call: |e, name, a| {
            let path = lexeme(name, 1, &a[0])?;
            let fetched = match e.router.io.read_file(&path) {
                Ok(text) => e.text_files.fetch(&path, text),
                // A file outside the folders a program may read, or too big,
                // is asmplan's refusal, not CLIPS's missing file.
                Err(why) if why.kind() != std::io::ErrorKind::NotFound => {
                    return Err(super::unreadable(name, &path, &why));
                }
                Err(_) => Err(FetchError {
                    id: "TEXTPRO1",
                    message: format!("Could not open file \"{path}\"."),
                }),
            };
            match fetched {
                Ok(0) => {
                    e.complain(RuleError::new("TEXTPRO3", "No entries found."))?;
                    Ok(Value::bool(false))
                }
                Ok(n) => Ok(Value::Int(n as i64)),
                Err(why) => {
                    e.complain(RuleError::new(why.id, why.message))?;
                    Ok(Value::bool(false))
                }
            }
        },
    },
    Builtin {
        names: &["toss"],
        arity: Arity::Exactly(1),
        call: |e, name, a| {
            let path = lexeme(name, 1, &a[0])?;
            Ok(Value::bool(e.text_files.toss(&path)))
        },
    },
    Builtin {
        names: &["print-region"],
        arity: Arity::AtLeast(2),
        call: |e, _name, a| {
            let router = match topic_text(&a[0]) {
                t if t == "t" => "stdout".to_string(),
                t => t,
            };
            let topics: Vec<String> = a[2..].iter().map(topic_text).collect();
            let Some(lines) = e.text_files.region(&topic_text(&a[1]), &topics) else {
                return Ok(Value::bool(false));
            };
            // One write a piece, as CLIPS prints it: an unknown router is
            // refused each time.
            for piece in std::iter::once("\n").chain(lines.iter().map(String::as_str)) {
                if let Err(why) = e.router.route(&router, piece) {
                    e.complain(why)?;
                }
            }
            Ok(Value::bool(true))
        },
    },
    Builtin {
        names: &["get-region"],
        arity: Arity::AtLeast(1),
        call: |e, _name, a| {
            let topics: Vec<String> = a[1..].iter().map(topic_text).collect();
            let mut text = e
                .text_files
                .region(&topic_text(&a[0]), &topics)
                .map(|lines| lines.concat())
                .unwrap_or_default();
            // CLIPS drops a last line end only when it is two characters.
            if text.ends_with("\r\n") || text.ends_with("\n\r") {
                text.truncate(text.len() - 2);
            }
            Ok(Value::string(&text))
        },
    },
    Builtin {
        names: &["eval"],
        arity: Arity::Exactly(1),
        call: |e, name, a| {
            let text = text(name, &a[0])?;
            let mut reader = crate::rules::lexer::Reader::new(&text);
            match reader.next_form()? {
                Some(form) => e.eval_text(&form),
                None => Err(RuleError::new("", "eval: an empty expression")),
            }
        },
    },
    Builtin {
        names: &["build"],
        arity: Arity::Exactly(1),
        call: |e, name, a| {
            let text = text(name, &a[0])?;
            // No construct is added while the network is being walked.
            if e.matching {
                return Ok(Value::bool(false));
            }
            // Text that does not open with a construct builds nothing, silently.
            let opens_construct = crate::rules::lexer::Reader::new(&text)
                .next_form()
                .ok()
                .flatten()
                .and_then(|form| form.head().map(|h| h.starts_with("def")))
                .unwrap_or(false);
            if !opens_construct {
                return Ok(Value::bool(false));
            }
            // TRUE when the construct was defined: an error in it is printed, and
            // the program goes on.
            let errors = e.errors_reported;
            e.load_text(&text, false)?;
            Ok(Value::bool(e.errors_reported == errors))
        },
    },
    Builtin {
        names: &[
            "ppdefrule",
            "ppdeftemplate",
            "ppdeffacts",
            "ppdefglobal",
            "ppdeffunction",
            "ppdefmodule",
        ],
        arity: Arity::Exactly(1),
        call: |e, name, a| {
            let construct = text(name, &a[0])?;
            e.print_construct(name.trim_start_matches("pp"), &construct)?;
            Ok(Value::Void)
        },
    },
    Builtin {
        names: &["list-defmodules"],
        arity: Arity::Exactly(0),
        call: |e, _name, _a| {
            let names = e.construct_names("defmodule");
            let mut text: String = names.iter().map(|n| format!("{n}\n")).collect();
            let word = if names.len() == 1 {
                "defmodule"
            } else {
                "defmodules"
            };
            text += &format!("For a total of {} {word}.\n", names.len());
            e.router.io.write("wdisplay", &text);
            Ok(Value::Void)
        },
    },
    Builtin {
        names: &[
            "list-defrules",
            "rules",
            "list-deftemplates",
            "list-deffacts",
            "list-defglobals",
            "list-deffunctions",
            "list-defgenerics",
        ],
        arity: Arity::Between(0, 1),
        call: |e, name, a| {
            // `rules` is CLIPS's older name of list-defrules.
            let plural = match name {
                "rules" => "defrules",
                _ => name.trim_start_matches("list-"),
            };
            // "deffacts" is its own singular.
            let kind = plural
                .strip_suffix('s')
                .filter(|k| *k != "deffact")
                .unwrap_or(plural);
            let lists: Vec<(usize, Vec<String>)> = module_scope(e, name, a.first())?
                .into_iter()
                .map(|m| {
                    let names = e.construct_names_in(kind, m);
                    (m, names.iter().map(|n| n.to_string()).collect())
                })
                .collect();
            let text = listing(e, a.first().is_some_and(is_star), lists, kind, plural);
            e.router.io.write("wdisplay", &text);
            Ok(Value::Void)
        },
    },
    Builtin {
        names: &["show-defglobals"],
        arity: Arity::Between(0, 1),
        call: |e, name, a| {
            let all = a.first().is_some_and(is_star);
            let mut text = String::new();
            for m in module_scope(e, name, a.first())? {
                let indent = if all {
                    text.push_str(&format!("{}:\n", e.templates.modules[m].name));
                    "   "
                } else {
                    ""
                };
                for g in e.construct_names_in("defglobal", m) {
                    let value = e
                        .global_values
                        .get(&super::modules::global_key(&e.templates, m, &g))
                        .map_or(String::new(), |v| v.written().to_string());
                    text.push_str(&format!("{indent}?*{g}* = {value}\n"));
                }
            }
            e.router.io.write("wdisplay", &text);
            Ok(Value::Void)
        },
    },
    Builtin {
        names: &["ppdefgeneric"],
        arity: Arity::Exactly(1),
        call: |e, name, a| {
            let generic = text(name, &a[0])?;
            e.ppdefgeneric(&generic)?;
            Ok(Value::Void)
        },
    },
    Builtin {
        names: &["ppdefmethod"],
        arity: Arity::Exactly(2),
        call: |e, name, a| {
            let generic = text(name, &a[0])?;
            let index = int(name, &a[1])?;
            e.ppdefmethod(&generic, index)?;
            Ok(Value::Void)
        },
    },
    Builtin {
        names: &["list-defmethods"],
        arity: Arity::Between(0, 1),
        call: |e, name, a| {
            let generic = a.first().map(|v| text(name, v)).transpose()?;
            e.list_defmethods(generic.as_deref())?;
            Ok(Value::Void)
        },
    },
    Builtin {
        names: &[
            "get-deffacts-list",
            "get-deffunction-list",
            "get-defgeneric-list",
            "get-defglobal-list",
            "get-defrule-list",
            "get-deftemplate-list",
        ],
        arity: Arity::Between(0, 1),
        call: |e, name, a| {
            let kind = &name["get-".len()..name.len() - "-list".len()];
            // CLIPS prints an unknown module's error and returns ().
            let modules = match module_scope(e, name, a.first()) {
                Err(why) => {
                    e.complain(why)?;
                    Vec::new()
                }
                Ok(scope) => scope,
            };
            // Every module's names are qualified with their module's.
            let qualify = a.first().is_some_and(is_star);
            let mut names = Vec::new();
            for m in modules {
                let module = &e.templates.modules[m].name;
                names.extend(e.construct_names_in(kind, m).iter().map(|n| {
                    if qualify {
                        Value::sym(&format!("{module}::{n}"))
                    } else {
                        Value::sym(n)
                    }
                }));
            }
            Ok(Value::multi(names))
        },
    },
    Builtin {
        names: &["get-defmodule-list"],
        arity: Arity::Exactly(0),
        call: |e, _name, _a| {
            let names = e.construct_names_in("defmodule", 0);
            Ok(Value::multi(names.iter().map(|n| Value::sym(n)).collect()))
        },
    },
    Builtin {
        names: &["get-defmethod-list"],
        arity: Arity::Between(0, 1),
        call: |e, name, a| {
            let generic = a.first().map(|v| text(name, v)).transpose()?;
            e.defmethod_list(generic.as_deref())
        },
    },
    Builtin {
        names: &["preview-generic"],
        arity: Arity::AtLeast(1),
        call: |e, name, a| {
            let generic = text(name, &a[0])?;
            e.preview_generic(&generic, a[1..].to_vec())?;
            Ok(Value::Void)
        },
    },
    Builtin {
        names: &[
            "undefrule",
            "undeffacts",
            "undeffunction",
            "undefglobal",
            "undeftemplate",
        ],
        arity: Arity::Exactly(1),
        call: |e, name, a| {
            let Value::Symbol(construct) = &a[0] else {
                return Err(expected(name, 1, "symbol"));
            };
            // `M::name` deletes M's construct: M is the current module meanwhile.
            let kind = name.trim_start_matches("un");
            let (module, bare) = e.owner_of(construct);
            let Some(module) = module else {
                e.complain(RuleError::new(
                    "PRNTUTIL1",
                    format!("Unable to find {kind} {construct}."),
                ))?;
                return Ok(Value::Void);
            };
            let current = std::mem::replace(&mut e.templates.current, module);
            let done = match name {
                "undefrule" => e.undefrule(bare),
                "undeffacts" => e.undeffacts(bare),
                "undefglobal" => e.undefglobal(bare),
                "undeftemplate" => e.undeftemplate(bare),
                _ => e.undeffunction(bare),
            };
            e.templates.current = current;
            // CLIPS prints why it deletes nothing and goes on with the actions.
            if let Err(why) = done {
                e.complain(why)?;
            }
            Ok(Value::Void)
        },
    },
    Builtin {
        names: &[
            "deftemplate-module",
            "deffacts-module",
            "defglobal-module",
            "deffunction-module",
            "defgeneric-module",
            "defrule-module",
        ],
        arity: Arity::Exactly(1),
        call: |e, name, a| {
            let kind = name.trim_end_matches("-module");
            let construct = text(name, &a[0])?;
            // A bare name is the construct the current module sees, its own or
            // imported, and gives its owner; `M::name` gives M when M sees it, as
            // CLIPS does, wherever it is defined.
            let module = match (split_name(&construct).0, e.owner_of(&construct)) {
                (Some(_), (m, bare)) => m.filter(|&m| e.visible_owner(kind, m, bare).is_some()),
                (None, (_, bare)) => e.visible_owner(kind, e.templates.current, bare),
            };
            match module {
                Some(m) => Ok(e.module_symbol(m)),
                None => {
                    e.complain(RuleError::new(
                        "PRNTUTIL1",
                        format!("Unable to find {kind} {construct}."),
                    ))?;
                    Ok(Value::bool(false))
                }
            }
        },
    },
    Builtin {
        names: &["undefgeneric"],
        arity: Arity::Exactly(1),
        call: |e, name, a| {
            let generic = text(name, &a[0])?;
            e.undefgeneric(&generic)?;
            Ok(Value::Void)
        },
    },
    Builtin {
        names: &["undefmethod"],
        arity: Arity::Exactly(2),
        call: |e, name, a| {
            let generic = text(name, &a[0])?;
            e.undefmethod(&generic, &a[1])?;
            Ok(Value::Void)
        },
    },
    Builtin {
        names: &["call-next-method"],
        arity: Arity::Exactly(0),
        call: |e, _name, _a| e.call_next_method(None),
    },
    Builtin {
        names: &["override-next-method"],
        arity: Arity::AtLeast(0),
        call: |e, _name, a| e.call_next_method(Some(a.to_vec())),
    },
    Builtin {
        names: &["next-methodp"],
        arity: Arity::Exactly(0),
        call: |e, _name, _a| Ok(Value::bool(e.next_methodp()?)),
    },
    Builtin {
        names: &["call-specific-method"],
        arity: Arity::AtLeast(2),
        call: |e, name, a| {
            let generic = text(name, &a[0])?;
            let index = int(name, &a[1])?;
            e.call_specific_method(&generic, index, a[2..].to_vec())
        },
    },
    Builtin {
        names: &["sort"],
        arity: Arity::AtLeast(1),
        call: |e, name, a| {
            let order = text(name, &a[0])?;
            let items: Vec<Value> = a[1..].iter().flat_map(Value::fields).collect();
            Ok(Value::multi(merge_sort(e, &order, items)?))
        },
    },
];

/// The modules a listing command covers: the current one, the one named,
/// or every one for `*`; CLIPS's messages for anything else.
fn module_scope(e: &Engine, name: &str, arg: Option<&Value>) -> Result<Vec<usize>> {
    let Some(arg) = arg else {
        return Ok(vec![e.templates.current]);
    };
    let Value::Symbol(module) = arg else {
        return Err(RuleError::new(
            "ARGACCES5",
            format!("Function {name} expected argument #1 to be of type symbol"),
        ));
    };
    if &**module == "*" {
        return Ok((0..e.templates.modules.len()).collect());
    }
    match e.templates.modules.iter().position(|m| *m.name == **module) {
        Some(m) => Ok(vec![m]),
        None => Err(RuleError::new(
            "ARGACCES5",
            format!("Function {name} expected argument #1 to be of type defmodule name"),
        )),
    }
}

fn is_star(v: &Value) -> bool {
    matches!(v, Value::Symbol(s) if &**s == "*")
}

/// What a listing command prints: the items one per line, under each
/// module's name (indented) when it covers every module; then their total,
/// unless there are none, where CLIPS prints nothing more.
fn listing(
    e: &Engine,
    every: bool,
    lists: Vec<(usize, Vec<String>)>,
    one: &str,
    many: &str,
) -> String {
    let mut text = String::new();
    let mut total = 0;
    for (m, items) in lists {
        if every {
            text += &format!("{}:\n", e.templates.modules[m].name);
        }
        for item in &items {
            text += &format!("{}{item}\n", if every { "   " } else { "" });
        }
        total += items.len();
    }
    if total > 0 {
        let word = if total == 1 { one } else { many };
        text += &format!("For a total of {total} {word}.\n");
    }
    text
}

/// Why a math function refuses its argument, as CLIPS's emathfun.c says it.
#[derive(Clone, Copy)]
enum MathError {
    Domain,
    Overflow,
    Singular,
}

fn domain(bad: bool) -> Option<MathError> {
    bad.then_some(MathError::Domain)
}

fn overflow(bad: bool) -> Option<MathError> {
    bad.then_some(MathError::Overflow)
}

/// Below CLIPS's SMALLEST_ALLOWED_NUMBER (1e-15), where its trigonometric
/// functions call a divisor zero.
fn near_zero(x: f64) -> bool {
    x.abs() < 1e-15
}

/// csch and coth, as CLIPS checks them: a pole at zero, and an overflow
/// within 1e-25 of it.
fn hyperbolic_pole(x: f64) -> Option<MathError> {
    singular(x == 0.0).or(overflow(x.abs() <= 1e-25))
}

fn singular(bad: bool) -> Option<MathError> {
    bad.then_some(MathError::Singular)
}

/// A one-argument math function (CLIPS's extended math library): the argument is a
/// number, `check` refuses it where CLIPS does, and the result is a float.
fn math(
    name: &str,
    v: &Value,
    f: fn(f64) -> f64,
    check: fn(f64) -> Option<MathError>,
) -> Result<Value> {
    let x = num(name, v)?;
    match check(x) {
        None => Ok(Value::Float(f(x))),
        Some(MathError::Domain) => Err(RuleError::new(
            "EMATHFUN1",
            format!("Domain error for {name} function."),
        )),
        Some(MathError::Overflow) => Err(RuleError::new(
            "EMATHFUN2",
            format!("Argument overflow for {name} function."),
        )),
        Some(MathError::Singular) => Err(RuleError::new(
            "EMATHFUN3",
            format!("Singularity at asymptote in {name} function."),
        )),
    }
}

/// Calls the function `name`, a deffunction or a built-in, as a call in a rule would.
fn call_by_name(e: &mut Engine, name: &str, args: Vec<Value>) -> Result<Value> {
    if let Some(f) = e.functions.get(name).cloned() {
        return e.call_function(&f, args);
    }
    match e.generics.get(name).cloned() {
        Some(g) => e.call_generic(g, args),
        None => e.builtin(name, args),
    }
}

/// CLIPS's `sort`: a stable merge sort in which `(order a b)` being TRUE puts `b`
/// before `a` (so `>` sorts ascending). Each comparison counts as a step
/// ([`super::Limits::max_steps`]).
fn merge_sort(e: &mut Engine, order: &str, mut items: Vec<Value>) -> Result<Vec<Value>> {
    if items.len() < 2 {
        return Ok(items);
    }
    let right = items.split_off(items.len() / 2);
    let (left, right) = (merge_sort(e, order, items)?, merge_sort(e, order, right)?);
    let mut out = Vec::with_capacity(left.len() + right.len());
    let (mut l, mut r) = (left.into_iter().peekable(), right.into_iter().peekable());
    while let (Some(a), Some(b)) = (l.peek(), r.peek()) {
        e.step()?;
        let swap = call_by_name(e, order, vec![a.clone(), b.clone()])?.is_true();
        out.extend(if swap { r.next() } else { l.next() });
    }
    out.extend(l);
    out.extend(r);
    Ok(out)
}

/// The fact index a fact function's argument gives: a fact address's, or a
/// non-negative integer; anything else is CLIPS's complaint, after which
/// the function gives FALSE (None).
fn fact_index(e: &mut Engine, name: &str, v: &Value) -> Result<Option<u64>> {
    match v {
        Value::Fact(id) => Ok(Some(*id)),
        Value::Int(i) if *i >= 0 => Ok(Some(*i as u64)),
        _ => {
            e.complain(RuleError::new(
                "ARGACCES5",
                format!(
                    "Function {name} expected argument #1 to be of type fact-address or fact-index"
                ),
            ))?;
            Ok(None)
        }
    }
}

/// As [`fact_index`], and the fact must be live: CLIPS complains of one
/// that is gone, and the function gives FALSE.
fn live_fact(e: &mut Engine, name: &str, v: &Value) -> Result<Option<u64>> {
    let Some(id) = fact_index(e, name, v)? else {
        return Ok(None);
    };
    if e.facts.contains(id) {
        return Ok(Some(id));
    }
    e.complain(RuleError::new(
        "PRNTUTIL1",
        format!("Unable to find fact f-{id}."),
    ))?;
    Ok(None)
}

/// Whether `name` is a function of the subset: a built-in or a special form that
/// the evaluator handles itself (`and`, `or`, which stop at the first decisive
/// argument).
pub fn is_function(name: &str) -> bool {
    SPECIAL_FORMS.contains(&name) || lookup(name).is_some()
}

/// Functions evaluated in [`super::actions`] because they must not evaluate all their
/// arguments first.
const SPECIAL_FORMS: &[&str] = &["and", "or"];

/// The arity of a built-in function, or None for a name that is not one (the
/// parser counts a call's arguments with it, as CLIPS does when it reads the call).
pub fn builtin_arity(name: &str) -> Option<Arity> {
    if SPECIAL_FORMS.contains(&name) {
        return Some(Arity::AtLeast(2));
    }
    lookup(name).map(|b| b.arity)
}

impl Arity {
    fn check(self, name: &str, args: &[Value]) -> Result<()> {
        match self.refuses(name, args.len()) {
            None => Ok(()),
            Some(message) => {
                Err(RuleError::new("ARGACCES4", message).hint(format!("got {}", args.len())))
            }
        }
    }
}

/// One built-in function, as CLIPS's `DefineFunction` declares one: its names (an
/// alias shares the entry), its arity, and the function, called with the engine, the
/// name it was called by, and the evaluated arguments.
pub struct Builtin {
    pub names: &'static [&'static str],
    pub arity: Arity,
    pub call: fn(&mut Engine, &str, &[Value]) -> Result<Value>,
}

/// The built-in named `name`.
fn lookup(name: &str) -> Option<&'static Builtin> {
    static INDEX: std::sync::OnceLock<rustc_hash::FxHashMap<&'static str, &'static Builtin>> =
        std::sync::OnceLock::new();
    INDEX
        .get_or_init(|| {
            BUILTINS
                .iter()
                .flat_map(|b| b.names.iter().map(move |n| (*n, b)))
                .collect()
        })
        .get(name)
        .copied()
}

/// Where `name` (`open`, `save-facts`) may write `path`: a plain relative path in
/// the output directory, which the program's Io then opens without following
/// links.
fn output_path(e: &Engine, name: &str, path: &str) -> Result<String> {
    let Some(dir) = e.router.out_dir.as_deref() else {
        return Err(RuleError::new(
            "",
            format!("{name} {path}: writing files needs an output directory (--out-dir DIR)"),
        ));
    };
    let p = std::path::Path::new(path);
    if p.is_absolute()
        || p.components()
            .any(|c| !matches!(c, std::path::Component::Normal(_)))
    {
        return Err(RuleError::new("", format!("{name} {path}: only plain relative paths inside the output directory are allowed (no absolute paths or ..)")));
    }
    Ok(format!("{dir}/{path}"))
}

/// Write `text` to `path` in the output directory, as `open` would: the same
/// sandbox, one private router, closed at once.
/// Writes a file whole into the output directory: TRUE, or FALSE after
/// CLIPS's ARGACCES2 when a folder on the way does not exist.
fn write_whole_file(e: &mut Engine, name: &str, path: &str, text: &str) -> Result<Value> {
    let full = output_path(e, name, path)?;
    // A router name no program can write: it starts with a space.
    let router = format!(" {name}");
    match e.router.io.open(&full, &router, false) {
        Ok(()) => {}
        Err(why) if why.kind() == std::io::ErrorKind::NotFound => {
            e.complain(RuleError::new(
                "ARGACCES2",
                format!("Function {name} was unable to open file {path}."),
            ))?;
            return Ok(Value::bool(false));
        }
        Err(why) => return Err(RuleError::new("", format!("{name} {path}: {why}"))),
    }
    e.router.io.write(&router, text);
    e.router.io.close(&router);
    Ok(Value::bool(true))
}

/// CLIPS's error for a zero divisor of `/`, `div` or `mod`.
fn divide_by_zero(name: &str) -> RuleError {
    RuleError::new(
        "PRNTUTIL7",
        format!("Attempt to divide by zero in {name} function."),
    )
}

fn wrong(name: &str, what: &str, v: &Value) -> RuleError {
    RuleError::new(
        "ARGACCES5",
        format!(
            "Function {name} expected {what}, not {} ({})",
            v.written(),
            v.type_name()
        ),
    )
}

fn count(name: &str, args: &[Value], min: usize, max: Option<usize>) -> Result<()> {
    let arity = match max {
        Some(m) if m == min => Arity::Exactly(m),
        Some(m) => Arity::Between(min, m),
        None => Arity::AtLeast(min),
    };
    arity.check(name, args)
}

/// Argument `k` (from 1) of an arithmetic or comparison function, with CLIPS's
/// message when it is not a number.
fn number(name: &str, k: usize, v: &Value) -> Result<f64> {
    v.as_number().ok_or_else(|| {
        RuleError::new(
            "ARGACCES5",
            format!("Function {name} expected argument #{k} to be of type integer or float"),
        )
    })
}

/// `(remove file)` and `(rename file new)`, inside the output directory: a
/// file that is not there is FALSE, as in CLIPS; a path the sandbox refuses
/// stops the run with the reason.
fn remove_or_rename(e: &mut Engine, name: &str, a: &[Value]) -> Result<Value> {
    let mut paths = Vec::new();
    for (k, v) in a.iter().enumerate() {
        match v {
            Value::Symbol(s) | Value::Str(s) => paths.push(output_path(e, name, s)?),
            _ => return Err(expected(name, k + 1, "symbol or string")),
        }
    }
    match e
        .router
        .io
        .remove(&paths[0], paths.get(1).map(String::as_str))
    {
        Ok(()) => Ok(Value::bool(true)),
        Err(why) if why.kind() == std::io::ErrorKind::NotFound => Ok(Value::bool(false)),
        Err(why) => Err(RuleError::new(
            "",
            format!("{name} {}: {why}", text(name, &a[0])?),
        )),
    }
}

/// A logical name given to an I/O function: `t` when there is none; a
/// symbol, string or number; anything else is CLIPS's IOFUN1.
pub(crate) fn logical_name(name: &str, v: Option<&Value>) -> Result<String> {
    match v {
        None => Ok("t".into()),
        Some(Value::Symbol(s) | Value::Str(s) | Value::Instance(s)) => Ok(s.to_string()),
        Some(v @ (Value::Int(_) | Value::Float(_))) => Ok(v.display().to_string()),
        Some(_) => Err(illegal_logical_name(name)),
    }
}

fn illegal_logical_name(name: &str) -> RuleError {
    RuleError::new(
        "IOFUN1",
        format!("Illegal logical name used for {name} function."),
    )
}

/// An integer argument `k`, or CLIPS's message for it (a float is not one).
fn integer_arg(name: &str, k: usize, v: &Value) -> Result<i64> {
    match v {
        Value::Int(i) => Ok(*i),
        _ => Err(expected(name, k, "integer")),
    }
}

/// A multifield argument `k`'s fields, or CLIPS's message for it.
fn multifield_arg(name: &str, k: usize, v: &Value) -> Result<Vec<Value>> {
    match v {
        Value::Multi(m) => Ok(m.to_vec()),
        _ => Err(expected(name, k, "multifield")),
    }
}

/// The fact `dependencies` and `dependents` ask about: an index or an
/// address of a fact that exists. A name would be an instance's, and
/// asmplan has none.
fn supported_fact(e: &Engine, name: &str, v: &Value) -> Result<u64> {
    match v {
        Value::Symbol(s) | Value::Str(s) | Value::Instance(s) => Err(RuleError::new(
            "PRNTUTIL1",
            format!("Unable to find instance {s}."),
        )),
        v => {
            let words = "instance address, instance name, fact address, integer, or symbol";
            fact_argument(e, name, v, words).map(|f| f.id)
        }
    }
}

/// The fact an index or an address names, which must exist; CLIPS's
/// messages for another type (`words`) and for no such fact.
fn fact_argument<'e>(e: &'e Engine, name: &str, v: &Value, words: &str) -> Result<&'e Fact> {
    let id = match v {
        Value::Int(i) if *i >= 0 => *i as u64,
        Value::Fact(id) => *id,
        Value::Int(i) => {
            let message = format!("Unable to find fact f-{i}.");
            return Err(RuleError::new("PRNTUTIL1", message));
        }
        _ => return Err(expected(name, 1, words)),
    };
    e.facts
        .get(id)
        .ok_or_else(|| RuleError::new("PRNTUTIL1", format!("Unable to find fact f-{id}.")))
}

/// A symbol's or string's text, or CLIPS's message for argument `k`.
fn lexeme(name: &str, k: usize, v: &Value) -> Result<String> {
    match v {
        Value::Symbol(s) | Value::Str(s) => Ok(s.to_string()),
        _ => Err(expected(name, k, "symbol or string")),
    }
}

/// A file, router or topic name of the text-processing functions, which
/// take any value: a number's text, and CLIPS's placeholder for the rest.
fn topic_text(v: &Value) -> String {
    match v {
        Value::Symbol(s) | Value::Str(s) => s.to_string(),
        Value::Int(_) | Value::Float(_) => v.display().to_string(),
        _ => "***ERROR***".to_string(),
    }
}

/// CLIPS's message for argument `k` (from 1) of the wrong type.
pub(crate) fn expected(name: &str, k: usize, what: &str) -> RuleError {
    RuleError::new(
        "ARGACCES5",
        format!("Function {name} expected argument #{k} to be of type {what}"),
    )
}

/// Divisor `k` (from 2) of `/` or `div`: CLIPS takes one that is not a number
/// as 0 once it has said so, and then says that it divides by zero.
fn divisor(name: &'static str, k: usize, v: &Value) -> Result<f64> {
    number(name, k, v).map_err(|mut e| {
        e.trail.push(Unwound::DivideByZero(name));
        e
    })
}

fn num(name: &str, v: &Value) -> Result<f64> {
    v.as_number().ok_or_else(|| wrong(name, "a number", v))
}

fn int(name: &str, v: &Value) -> Result<i64> {
    match v {
        Value::Int(i) => Ok(*i),
        Value::Float(f) => Ok(*f as i64),
        _ => Err(wrong(name, "an integer", v)),
    }
}

/// The 1-based inclusive range `from..=to` of a multifield of `len`
/// items, as a 0-based range; out of bounds is CLIPS's MULTIFUN1.
fn index_range(name: &str, from: &Value, to: &Value, len: usize) -> Result<std::ops::Range<usize>> {
    let (from, to) = (int(name, from)?, int(name, to)?);
    if from < 1 || to > len as i64 || from > to {
        let range = if from == to {
            format!("{from}")
        } else {
            format!("range {from}..{to}")
        };
        return Err(RuleError::new(
            "MULTIFUN1",
            format!("Multifield index {range} out of range 1..{len} in function {name}."),
        ));
    }
    Ok(from as usize - 1..to as usize)
}

/// A CLIPS setting's `set-` function: the new value is whether `to` is not
/// FALSE; the old one is returned.
fn swap(flag: &mut bool, to: &Value) -> Value {
    Value::bool(std::mem::replace(flag, to.is_true()))
}

/// How `printout` writes a value: `crlf`, `tab`, `vtab` and `ff` as control
/// characters, anything else as it displays.
pub(crate) fn printed(out: &mut String, v: &Value) {
    match v {
        Value::Symbol(s) if &**s == "crlf" => out.push('\n'),
        Value::Symbol(s) if &**s == "tab" => out.push('\t'),
        Value::Symbol(s) if &**s == "vtab" => out.push('\u{b}'),
        Value::Symbol(s) if &**s == "ff" => out.push('\u{c}'),
        v => out.push_str(&v.display().to_string()),
    }
}

pub(crate) fn text(name: &str, v: &Value) -> Result<String> {
    match v {
        Value::Symbol(s) | Value::Str(s) | Value::Instance(s) => Ok(s.to_string()),
        Value::Int(_) | Value::Float(_) | Value::Fact(_) => Ok(v.display().to_string()),
        _ => Err(wrong(name, "a symbol, string or number", v)),
    }
}

/// Integer arithmetic while every argument is an integer, as CLIPS does.
fn arith(
    name: &str,
    args: &[Value],
    int_op: fn(i64, i64) -> Option<i64>,
    float_op: fn(f64, f64) -> f64,
) -> Result<Value> {
    count(name, args, 1, None)?;
    let mut acc = args[0].clone();
    number(name, 1, &acc)?;
    for (k, v) in args.iter().enumerate().skip(1) {
        acc = match (&acc, v) {
            (Value::Int(a), Value::Int(b)) => match int_op(*a, *b) {
                Some(r) => Value::Int(r),
                None => Value::Float(float_op(*a as f64, *b as f64)),
            },
            _ => Value::Float(float_op(number(name, k, &acc)?, number(name, k + 1, v)?)),
        };
    }
    Ok(acc)
}

fn compare(name: &str, args: &[Value], ok: fn(std::cmp::Ordering) -> bool) -> Result<Value> {
    count(name, args, 1, None)?;
    for (k, w) in args.windows(2).enumerate() {
        let (a, b) = (number(name, k + 1, &w[0])?, number(name, k + 2, &w[1])?);
        let ord = match (&w[0], &w[1]) {
            (Value::Int(x), Value::Int(y)) => x.cmp(y),
            _ => a.partial_cmp(&b).unwrap_or(std::cmp::Ordering::Equal),
        };
        if !ok(ord) {
            return Ok(Value::bool(false));
        }
    }
    Ok(Value::bool(true))
}

impl Engine {
    /// Calls the built-in function `name` (see [`BUILTINS`]).
    pub(crate) fn builtin(&mut self, name: &str, args: Vec<Value>) -> Result<Value> {
        let Some(f) = lookup(name) else {
            return Err(RuleError::new(
                "EXPRNPSR3",
                format!("Missing function declaration for {name}"),
            ));
        };
        f.arity.check(name, &args)?;
        (f.call)(self, name, &args)
    }
}

/// A directive's width or precision: None when absent, `usize::MAX` when too large to
/// read (refused as over [`MAX_FORMAT_WIDTH`]).
fn field_number(digits: &str) -> Option<usize> {
    (!digits.is_empty()).then(|| digits.parse().unwrap_or(usize::MAX))
}

/// The widest field and longest precision a `format` directive may ask for.
pub const MAX_FORMAT_WIDTH: usize = 10_000;

/// One directive of a `format` control string, as CLIPS 6.30 reads it
/// (iofun.c): after `%`, either a character that takes no argument (`n`, `r`,
/// `t`, `v`, `%`), or digits, `.` and `-` up to a conversion (`d o x u c s e
/// f g`). Any other character makes the directive invalid; the text read so far
/// is what CLIPS names in its message.
enum Directive {
    /// Text printed as it is: a fixed escape, or a directive the string ended
    /// in (CLIPS prints what it had read).
    Text(String),
    /// A conversion with its flags, width and precision, taking one argument.
    Takes {
        spec: String,
        kind: char,
    },
    Invalid(String),
}

/// The directive after the `%` at byte `*at`; `*at` moves past it.
fn directive(control: &str, at: &mut usize) -> Directive {
    let rest = &control[*at..];
    if let Some(c) = rest.chars().next() {
        let fixed = match c {
            'n' => Some("\n"),
            'r' => Some("\r"),
            't' => Some("\t"),
            'v' => Some("\u{b}"),
            '%' => Some("%"),
            _ => None,
        };
        if let Some(text) = fixed {
            *at += 1;
            return Directive::Text(text.into());
        }
    }
    let mut spec = String::new();
    for c in rest.chars() {
        if c == '%' {
            break;
        }
        *at += c.len_utf8();
        if matches!(c, 'd' | 'o' | 'x' | 'u' | 'c' | 's' | 'e' | 'f' | 'g') {
            return Directive::Takes { spec, kind: c };
        }
        spec.push(c);
        if !(c.is_ascii_digit() || matches!(c, '.' | '-')) {
            return Directive::Invalid(format!("%{spec}"));
        }
    }
    Directive::Text(format!("%{spec}"))
}

/// CLIPS's `format` of `args` (the arguments after the control string, so
/// argument k of the call is `args[k - 3]`): the control string is checked
/// whole first (an invalid directive, then the count of arguments, which must
/// be exact), then each directive prints its argument as C's printf does.
///
/// The outer error stops the caller; the inner one is a `%c` given neither a
/// symbol, a string nor an integer, which CLIPS prints while `format` returns
/// "" and the caller goes on.
pub fn format(control: &str, args: &[Value]) -> Result<std::result::Result<String, RuleError>> {
    // The text before each directive, and the directive.
    let mut pieces = Vec::new();
    let mut at = 0;
    while let Some(k) = control[at..].find('%') {
        let before = &control[at..at + k];
        at += k + 1;
        match directive(control, &mut at) {
            Directive::Invalid(text) => {
                return Err(RuleError::new(
                    "IOFUN3",
                    format!("Invalid format flag \"{text}\" specified in format function."),
                ))
            }
            d => pieces.push((before, d)),
        }
    }
    let wanted = pieces
        .iter()
        .filter(|(_, d)| matches!(d, Directive::Takes { .. }))
        .count();
    if wanted != args.len() {
        return Err(RuleError::new(
            "ARGACCES4",
            format!(
                "Function format expected exactly {} argument(s)",
                wanted + 2
            ),
        ));
    }
    let mut out = String::new();
    let mut next = args.iter().zip(3..);
    for (before, d) in pieces {
        out.push_str(before);
        match d {
            Directive::Takes { spec, kind } => {
                // One argument for each conversion, as counted above.
                let Some((arg, k)) = next.next() else { break };
                match conversion(&spec, kind, arg, k)? {
                    Ok(text) => out.push_str(&text),
                    Err(soft) => return Ok(Err(soft)),
                }
            }
            Directive::Text(text) | Directive::Invalid(text) => out.push_str(&text),
        }
    }
    out.push_str(&control[at..]);
    Ok(Ok(out))
}

/// One conversion of `format` (argument `k` of the call), as printf prints it
/// with the flags CLIPS lets through: `-` (left-justify), a leading `0`
/// (zero-pad numbers), a width and a precision.
fn conversion(
    spec: &str,
    kind: char,
    arg: &Value,
    k: usize,
) -> Result<std::result::Result<String, RuleError>> {
    let left = spec.starts_with('-');
    let digits = spec.trim_start_matches('-');
    // printf prints a directive it cannot read (a second `.`, a `-` after the
    // width) as it stands, with the `ll` CLIPS puts before an integer
    // conversion.
    if digits.contains('-') || digits.matches('.').count() > 1 {
        let long = if matches!(kind, 'd' | 'o' | 'x' | 'u') {
            "ll"
        } else {
            ""
        };
        return Ok(Ok(format!("%{spec}{long}{kind}")));
    }
    let zero = digits.starts_with('0');
    let (width, precision) = match digits.split_once('.') {
        Some((w, p)) => (field_number(w), Some(field_number(p).unwrap_or(0))),
        None => (field_number(digits), None),
    };
    if width.unwrap_or(0) > MAX_FORMAT_WIDTH || precision.unwrap_or(0) > MAX_FORMAT_WIDTH {
        return Err(RuleError::new(
            "",
            format!("format: %{spec}{kind} asks for more than {MAX_FORMAT_WIDTH} characters"),
        ));
    }
    let number = || number("format", k, arg);
    let body = match kind {
        'd' | 'o' | 'x' | 'u' => {
            let n = match arg {
                Value::Int(i) => *i,
                // CLIPS truncates a float.
                _ => number()? as i64,
            };
            let mut text = match kind {
                'd' => n.unsigned_abs().to_string(),
                'o' => format!("{:o}", n as u64),
                'x' => format!("{:x}", n as u64),
                _ => (n as u64).to_string(),
            };
            if let Some(p) = precision {
                let pad = p.saturating_sub(text.len());
                text.insert_str(0, &"0".repeat(pad));
            }
            if kind == 'd' && n < 0 {
                text.insert(0, '-');
            }
            text
        }
        'f' => format!("{:.*}", precision.unwrap_or(6), number()?),
        'e' => format_e(number()?, precision.unwrap_or(6)),
        'g' => format_g(number()?, precision.unwrap_or(6), false),
        's' => {
            let s = match arg {
                Value::Symbol(s) | Value::Str(s) => s.to_string(),
                _ => return Err(expected("format", k, "symbol or string")),
            };
            match precision {
                Some(p) => s.chars().take(p).collect(),
                None => s,
            }
        }
        _ => match arg {
            Value::Symbol(s) | Value::Str(s) => s.chars().take(1).collect(),
            Value::Int(i) => char::from(*i as u8).to_string(),
            _ => return Ok(Err(expected("format", k, "symbol, string, or integer"))),
        },
    };
    let pad = width.unwrap_or(0).saturating_sub(body.chars().count());
    let mut out = String::with_capacity(body.len() + pad);
    if left {
        out.push_str(&body);
        out.extend(std::iter::repeat_n(' ', pad));
    } else if zero
        && (matches!(kind, 'f' | 'e' | 'g')
            || matches!(kind, 'd' | 'o' | 'x' | 'u') && precision.is_none())
    {
        let (sign, digits) = body
            .strip_prefix('-')
            .map_or(("", body.as_str()), |d| ("-", d));
        out.push_str(sign);
        out.extend(std::iter::repeat_n('0', pad));
        out.push_str(digits);
    } else {
        out.extend(std::iter::repeat_n(' ', pad));
        out.push_str(&body);
    }
    Ok(Ok(out))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_has_one_entry_and_arity_is_checked_before_the_call() {
        let mut names: Vec<&str> = BUILTINS
            .iter()
            .flat_map(|b| b.names.iter().copied())
            .collect();
        let all = names.len();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), all, "a name in two entries");
        assert!(names.iter().chain(SPECIAL_FORMS).all(|n| is_function(n)));
        assert!(!is_function("no-such-function"));
        let mut engine = Engine::new(Box::new(crate::rules::BufferIo::default()));
        let e = engine.builtin("nth$", vec![Value::Int(1)]).unwrap_err();
        assert_eq!(
            (e.id, e.message.as_str(), e.hint.as_deref()),
            (
                "ARGACCES4",
                "Function nth$ expected exactly 2 argument(s)",
                Some("got 1")
            )
        );
        let e = engine.builtin("no-such-function", vec![]).unwrap_err();
        assert_eq!(e.id, "EXPRNPSR3");
        assert_eq!(
            engine
                .builtin(
                    "nth",
                    vec![
                        Value::Int(2),
                        Value::multi(vec![Value::Int(5), Value::Int(6)])
                    ]
                )
                .unwrap(),
            Value::Int(6)
        );
    }

    /// The same directives printed by CLIPS 6.30 (probe p2.clp).
    #[test]
    #[allow(clippy::approx_constant)] // 3.14159 is the probe's value, not π
    fn format_matches_clips() {
        let args = [
            Value::Int(12),
            Value::Int(3),
            Value::Int(4),
            Value::Float(1.5),
            Value::Float(2.345),
            Value::Float(12345.678),
            Value::Float(0.0001),
            Value::Float(3.14159),
            Value::sym("abc"),
            Value::string("q"),
            Value::sym("x"),
        ];
        let s = format("%d|%5d|%-5d|%f|%.2f|%e|%g|%10.3g|%s|%5s|%-5s|%%|%n", &args)
            .unwrap()
            .unwrap();
        assert_eq!(
            s,
            "12|    3|4    |1.500000|2.35|1.234568e+04|0.0001|      3.14|abc|    q|x    |%|\n"
        );
        assert_eq!(format("%d", &[Value::Float(3.7)]).unwrap().unwrap(), "3");
        // What CLIPS 6.30 prints for `(format nil "%ld" 5)`.
        let e = format("%ld", &[Value::Int(5)]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "[IOFUN3] Invalid format flag \"%l\" specified in format function."
        );
    }

    /// What CLIPS 6.30 prints for arguments outside a math function's domain.
    #[test]
    fn math_errors_are_clips_messages() {
        let mut engine = Engine::new(Box::new(crate::rules::BufferIo::default()));
        let mut error =
            |name: &str, x: Value| engine.builtin(name, vec![x]).unwrap_err().to_string();
        assert_eq!(
            error("acos", Value::Int(2)),
            "[EMATHFUN1] Domain error for acos function."
        );
        assert_eq!(
            error("log", Value::Int(0)),
            "[EMATHFUN2] Argument overflow for log function."
        );
        assert_eq!(
            error("log", Value::Int(-1)),
            "[EMATHFUN1] Domain error for log function."
        );
        assert_eq!(
            error("sqrt", Value::Int(-1)),
            "[EMATHFUN1] Domain error for sqrt function."
        );
        assert_eq!(
            error("cot", Value::Int(0)),
            "[EMATHFUN3] Singularity at asymptote in cot function."
        );
    }

    #[test]
    fn read_tokens() {
        assert_eq!(read_token("  yes  no").0, Value::sym("yes"));
        assert_eq!(read_token("42").0, Value::Int(42));
        assert_eq!(read_token("\"a b\" c").0, Value::string("a b"));
    }
}
