//! CLIPS values and how CLIPS 6.30 prints them.
//!
//! Floats print with 15 significant digits (C's `%.15g`) and gain `.0` when
//! that text looks like an integer, so `(/ 4 2)` prints `2.0` and `1e20`
//! prints `1e+20`, exactly as CLIPS's `PrintFloat` does.

use std::fmt;
use std::hash::{Hash, Hasher};
use std::rc::Rc;

/// One CLIPS value. Equality is CLIPS's `eq`: same type and same value, so
/// `1` and `1.0` differ (use [`Value::num_eq`] for `=`).
#[derive(Clone, Debug)]
pub enum Value {
    Symbol(Rc<str>),
    Str(Rc<str>),
    Int(i64),
    Float(f64),
    Multi(Rc<[Value]>),
    /// A fact address; prints as `<Fact-N>`.
    Fact(u64),
    /// An instance name, `[name]`. asmplan has no instances (COOL); the name
    /// is a value of its own type, as CLIPS reads and prints it.
    Instance(Rc<str>),
    /// The address a slot of an address type derives when it has no
    /// default: it points at nothing.
    NullAddress(AddressKind),
    /// The value of functions that return nothing (printout, retract...).
    Void,
}

/// What a [`Value::NullAddress`] would point at.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AddressKind {
    Instance,
    Fact,
    External,
}

impl PartialEq for Value {
    #[inline]
    fn eq(&self, other: &Value) -> bool {
        match (self, other) {
            (Value::Int(a), Value::Int(b)) => a == b,
            // Symbols are interned (see `Value::sym`): equal text, same pointer.
            (Value::Symbol(a), Value::Symbol(b)) => Rc::ptr_eq(a, b),
            (Value::Str(a), Value::Str(b)) => Rc::ptr_eq(a, b) || a == b,
            (Value::Float(a), Value::Float(b)) => a.to_bits() == b.to_bits() || a == b,
            (Value::Multi(a), Value::Multi(b)) => a == b,
            (Value::Fact(a), Value::Fact(b)) => a == b,
            (Value::Instance(a), Value::Instance(b)) => a == b,
            (Value::NullAddress(a), Value::NullAddress(b)) => a == b,
            (Value::Void, Value::Void) => true,
            _ => false,
        }
    }
}

thread_local! {
    /// Every symbol's text once, so symbol equality is pointer equality.
    static SYMBOLS: std::cell::RefCell<rustc_hash::FxHashSet<Rc<str>>> = Default::default();
}

impl Eq for Value {}

impl Hash for Value {
    fn hash<H: Hasher>(&self, state: &mut H) {
        std::mem::discriminant(self).hash(state);
        match self {
            // Interned: the pointer names the text, and is cheaper to hash.
            Value::Symbol(s) => (Rc::as_ptr(s) as *const u8 as usize).hash(state),
            Value::Str(s) => s.hash(state),
            Value::Int(i) => i.hash(state),
            // 0.0 and -0.0 are eq in CLIPS; hash them alike.
            Value::Float(f) => (if *f == 0.0 { 0 } else { f.to_bits() }).hash(state),
            Value::Multi(m) => m.hash(state),
            Value::Fact(n) => n.hash(state),
            Value::Instance(s) => s.hash(state),
            Value::NullAddress(kind) => kind.hash(state),
            Value::Void => {}
        }
    }
}

impl Value {
    /// A symbol, interned: the same text always gives the same pointer.
    pub fn sym(s: &str) -> Value {
        SYMBOLS.with(|table| {
            let mut table = table.borrow_mut();
            match table.get(s) {
                Some(rc) => Value::Symbol(rc.clone()),
                None => {
                    let rc: Rc<str> = Rc::from(s);
                    table.insert(rc.clone());
                    Value::Symbol(rc)
                }
            }
        })
    }
    pub fn string(s: &str) -> Value {
        Value::Str(Rc::from(s))
    }
    pub fn bool(b: bool) -> Value {
        thread_local! {
            static TRUE_FALSE: (Value, Value) = (Value::sym("TRUE"), Value::sym("FALSE"));
        }
        TRUE_FALSE.with(|(t, f)| if b { t.clone() } else { f.clone() })
    }
    pub fn multi(items: Vec<Value>) -> Value {
        Value::Multi(Rc::from(items))
    }
    /// CLIPS truth: everything but the symbol FALSE is true.
    pub fn is_true(&self) -> bool {
        !matches!(self, Value::Symbol(s) if s.len() == 5 && &**s == "FALSE")
    }
    pub fn as_number(&self) -> Option<f64> {
        match self {
            Value::Int(i) => Some(*i as f64),
            Value::Float(f) => Some(*f),
            _ => None,
        }
    }
    pub fn is_number(&self) -> bool {
        matches!(self, Value::Int(_) | Value::Float(_))
    }
    /// Text of a symbol or string (the lexeme).
    pub fn lexeme(&self) -> Option<&str> {
        match self {
            Value::Symbol(s) | Value::Str(s) => Some(s),
            _ => None,
        }
    }
    /// Numeric equality (`=`): 1 = 1.0.
    pub fn num_eq(&self, other: &Value) -> Option<bool> {
        match (self, other) {
            (Value::Int(a), Value::Int(b)) => Some(a == b),
            _ => Some(self.as_number()? == other.as_number()?),
        }
    }
    /// The fields of a multifield, or the value itself as a one-field list.
    pub fn fields(&self) -> Vec<Value> {
        match self {
            Value::Multi(m) => m.to_vec(),
            Value::Void => Vec::new(),
            v => vec![v.clone()],
        }
    }
    pub fn type_name(&self) -> &'static str {
        match self {
            Value::Symbol(_) => "SYMBOL",
            Value::Str(_) => "STRING",
            Value::Int(_) => "INTEGER",
            Value::Float(_) => "FLOAT",
            Value::Multi(_) => "MULTIFIELD",
            Value::Fact(_) => "FACT-ADDRESS",
            Value::Instance(_) => "INSTANCE-NAME",
            Value::NullAddress(AddressKind::Instance) => "INSTANCE-ADDRESS",
            Value::NullAddress(AddressKind::Fact) => "FACT-ADDRESS",
            Value::NullAddress(AddressKind::External) => "EXTERNAL-ADDRESS",
            Value::Void => "VOID",
        }
    }
    /// How `printout` shows the value: strings without quotes, multifields
    /// in parentheses.
    pub fn display(&self) -> Display<'_> {
        Display {
            value: self,
            quoted: false,
            parens: true,
        }
    }
    /// How facts and `(facts)` show a value: strings quoted, multifields in
    /// parentheses.
    pub fn written(&self) -> Display<'_> {
        Display {
            value: self,
            quoted: true,
            parens: true,
        }
    }
}

pub struct Display<'a> {
    value: &'a Value,
    quoted: bool,
    parens: bool,
}

impl fmt::Display for Display<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.value {
            Value::Symbol(s) => f.write_str(s),
            Value::Str(s) if self.quoted => write_quoted(f, s),
            Value::Str(s) => f.write_str(s),
            Value::Int(i) => write!(f, "{i}"),
            Value::Float(x) => f.write_str(&float_text(*x)),
            Value::Fact(n) => write!(f, "<Fact-{n}>"),
            Value::Instance(s) => write!(f, "[{s}]"),
            Value::NullAddress(AddressKind::Instance) => f.write_str("<Dummy Instance>"),
            Value::NullAddress(AddressKind::Fact) => f.write_str("<Dummy Fact>"),
            // C's %p of a null pointer, as glibc prints it.
            Value::NullAddress(AddressKind::External) => f.write_str("<Pointer-C-(nil)>"),
            Value::Void => Ok(()),
            Value::Multi(items) => {
                if self.parens {
                    f.write_str("(")?;
                }
                for (i, item) in items.iter().enumerate() {
                    if i > 0 {
                        f.write_str(" ")?;
                    }
                    // Strings inside a multifield are always quoted.
                    write!(
                        f,
                        "{}",
                        Display {
                            value: item,
                            quoted: true,
                            parens: true
                        }
                    )?;
                }
                if self.parens {
                    f.write_str(")")?;
                }
                Ok(())
            }
        }
    }
}

fn write_quoted(f: &mut fmt::Formatter<'_>, s: &str) -> fmt::Result {
    f.write_str("\"")?;
    for c in s.chars() {
        if c == '"' || c == '\\' {
            f.write_str("\\")?;
        }
        write!(f, "{c}")?;
    }
    f.write_str("\"")
}

/// CLIPS's float text: `%.15g`, plus `.0` when the result has neither a
/// point nor an exponent.
pub fn float_text(x: f64) -> String {
    let mut s = format_g(x, 15, false);
    if !s.contains(['.', 'e', 'n', 'i']) {
        s.push_str(".0");
    }
    s
}

/// C's `%.{precision}g` (`alt` is the `#` flag: keep trailing zeros).
pub fn format_g(x: f64, precision: usize, alt: bool) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    let p = precision.max(1);
    if x == 0.0 {
        let zero = if alt {
            format!("{:.*}", p - 1, 0.0)
        } else {
            "0".into()
        };
        return if x.is_sign_negative() {
            format!("-{zero}")
        } else {
            zero
        };
    }
    // The exponent after rounding to p significant digits.
    let sci = format!("{:.*e}", p - 1, x);
    let (mantissa, exp) = sci.split_once('e').expect("exponent");
    let exp: i32 = exp.parse().expect("exponent digits");
    if exp < -4 || exp >= p as i32 {
        let m = if alt {
            mantissa.to_string()
        } else {
            trim_zeros(mantissa)
        };
        let sign = if exp < 0 { '-' } else { '+' };
        format!("{m}e{sign}{:02}", exp.abs())
    } else {
        let decimals = (p as i32 - 1 - exp).max(0) as usize;
        let fixed = format!("{:.*}", decimals, x);
        if alt {
            fixed
        } else {
            trim_zeros(&fixed)
        }
    }
}

fn trim_zeros(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

/// C's `%.{precision}e`: two-digit exponent at least.
pub fn format_e(x: f64, precision: usize) -> String {
    if !x.is_finite() {
        return format_g(x, precision, false);
    }
    let sci = format!("{:.*e}", precision, x);
    let (mantissa, exp) = sci.split_once('e').expect("exponent");
    let exp: i32 = exp.parse().expect("exponent digits");
    let sign = if exp < 0 { '-' } else { '+' };
    format!("{mantissa}e{sign}{:02}", exp.abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values printed by CLIPS 6.30 for the same numbers (probe p2.clp).
    #[test]
    fn floats_print_as_clips_does() {
        assert_eq!(float_text(2.0), "2.0");
        assert_eq!(float_text(1.0 / 3.0), "0.333333333333333");
        assert_eq!(float_text(1e20), "1e+20");
        assert_eq!(float_text(0.1), "0.1");
        assert_eq!(float_text(1e17), "1e+17");
        assert_eq!(float_text(3e-5), "3e-05");
        assert_eq!(float_text(1.5e10), "15000000000.0");
        assert_eq!(float_text(123456789012345678.0), "1.23456789012346e+17");
        assert_eq!(float_text(-0.0), "-0.0");
        assert_eq!(float_text(1e-7), "1e-07");
        assert_eq!(float_text(100.0), "100.0");
        assert_eq!(float_text(2.5), "2.5");
    }

    #[test]
    #[allow(clippy::approx_constant)] // 3.14159 is the probe's value, not π
    fn c_style_g_and_e() {
        assert_eq!(format_g(0.0001, 6, false), "0.0001");
        assert_eq!(format_g(3.14159, 3, false), "3.14");
        assert_eq!(format_e(12345.678, 6), "1.234568e+04");
        assert_eq!(format_g(1234567.0, 6, false), "1.23457e+06");
    }

    #[test]
    fn eq_is_typed() {
        assert_ne!(Value::Int(1), Value::Float(1.0));
        assert_eq!(Value::Int(1).num_eq(&Value::Float(1.0)), Some(true));
        assert_ne!(Value::sym("a"), Value::string("a"));
    }
}
