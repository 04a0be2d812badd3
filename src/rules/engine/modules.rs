//! The engine's side of modules and the focus stack: the focus functions
//! with their `(watch focus)` trace, and `defmodule`. The stack itself is
//! [`crate::rules::focus::FocusStack`].

use std::rc::Rc;

use crate::rules::ast::Expr;
use crate::rules::error::{Echo, Phase, Pos, Result, RuleError};
use crate::rules::facts::Templates;
use crate::rules::lexer::Sexp;
use crate::rules::modules::{parse_defmodule, split_name, visible_in, Kind};
use crate::rules::value::Value;

use super::Engine;

impl Engine {
    fn module_name(&self, module: usize) -> &str {
        &self.templates.modules[module].name
    }

    /// A module's name as a symbol (what the focus functions return).
    pub(crate) fn module_symbol(&self, module: usize) -> Value {
        Value::sym(self.module_name(module))
    }

    /// The module a construct name means and the bare name: `M::name` is M's
    /// (None for an unknown M), a bare name the current module's.
    pub(crate) fn owner_of<'a>(&self, name: &'a str) -> (Option<usize>, &'a str) {
        match split_name(name) {
            (None, bare) => (Some(self.templates.current), bare),
            (Some(m), bare) => (self.templates.module(m), bare),
        }
    }

    /// The module whose construct `name` of `kind` module `from` sees: its own,
    /// or one it imports ([`visible_in`]).
    pub(crate) fn visible_owner(&self, kind: &str, from: usize, name: &str) -> Option<usize> {
        visible_in(&self.templates.modules, from, Kind::of(kind), name, |m| {
            self.construct_names_in(kind, m)
                .iter()
                .any(|n| &**n == name)
        })
    }

    /// Under `(watch focus)`: `==> Focus A from B`, `<== Focus A to B`, or the
    /// same without the other module.
    fn trace_focus(&mut self, arrow: &str, module: usize, word: &str, other: Option<usize>) {
        if !self.watch.focus {
            return;
        }
        let name = self.module_name(module);
        let text = match other {
            Some(o) => format!("{arrow} Focus {name} {word} {}\n", self.module_name(o)),
            None => format!("{arrow} Focus {name}\n"),
        };
        self.router.io.write("wtrace", &text);
    }

    /// Push a module onto the focus stack, unless it is on top already.
    pub(crate) fn focus_on(&mut self, module: usize) {
        self.templates.current = module;
        if let Some(from) = self.focus.push(module) {
            self.trace_focus("==>", module, "from", from);
        }
    }

    /// Pop the top of the focus stack; the module popped.
    pub(crate) fn pop_focus(&mut self) -> Option<usize> {
        let module = self.focus.pop()?;
        self.trace_focus("<==", module, "to", self.focus.top());
        if let Some(top) = self.focus.top() {
            self.templates.current = top;
        }
        Some(module)
    }

    /// Take a module's topmost entry off the focus stack (`return` in a RHS).
    pub(crate) fn remove_focus(&mut self, module: usize) {
        if self.focus.top() == Some(module) {
            self.pop_focus();
        } else if self.focus.remove(module) {
            self.trace_focus("<==", module, "to", None);
        }
    }

    /// `reset` and `clear-focus-stack`: empty the stack, top first.
    pub(crate) fn clear_focus(&mut self) {
        while self.pop_focus().is_some() {}
    }

    /// `reset`: the stack holds MAIN alone (auto-focus rules that the reset
    /// activates push theirs on it; the reset ends with MAIN current).
    pub(crate) fn reset_focus(&mut self) {
        self.clear_focus();
        self.focus_on(0);
    }

    /// The module a name means, or CLIPS's error for an unknown one.
    pub(crate) fn find_module(&self, name: &str) -> Result<usize> {
        self.templates
            .module(name)
            .ok_or_else(|| RuleError::new("PRNTUTIL1", format!("Unable to find defmodule {name}.")))
    }

    /// Make the module of a construct named `M::x` the current one; `name_at` is
    /// where the name is, which CLIPS echoes through, with no blank line first.
    pub(crate) fn enter_module(&mut self, name: &str, name_at: Pos) -> Result<()> {
        let m = self.find_module(name).map_err(|e| {
            let mut e = e.or_at(name_at).echo(Echo::Token(name_at));
            e.phase = Phase::Counted;
            e
        })?;
        self.templates.current = m;
        Ok(())
    }

    /// `(defmodule ...)`: MAIN may be given its exports once (CLIPS warns that it
    /// redefines it); any other name is new. The module becomes the current one.
    pub(crate) fn define_module(&mut self, items: &[Sexp], pos: Pos) -> Result<()> {
        // Module m has the construct when it sees it: its own or one it imports,
        // which an export passes on.
        let defined = |m: usize, kind: Kind, name: &str| {
            self.visible_owner(kind.construct(), m, name).is_some()
        };
        let module = parse_defmodule(items, pos, &self.templates.modules, &defined)?;
        if let Some(clash) = self.templates.import_conflict(&module) {
            return Err(RuleError::at(
                pos,
                "CSTRCPSR3",
                format!(
                    "Cannot define defmodule {} because of an import/export conflict caused by the deftemplate {clash}.",
                    module.name
                ),
            )
            .echo(Echo::Whole));
        }
        match self.templates.module(&module.name) {
            Some(0) => {
                self.echo_construct("defmodule", "MAIN", true, "");
                self.templates.modules[0] = module;
                self.templates.current = 0;
                self.keep_module_text(items, pos, "MAIN");
            }
            Some(_) => {
                return Err(RuleError::at(
                    pos,
                    "CSTRCPSR4",
                    format!(
                        "Cannot redefine defmodule {} while it is in use",
                        module.name
                    ),
                ))
            }
            None => {
                let name = module.name.clone();
                self.templates.modules.push(module);
                self.templates.current = self.templates.modules.len() - 1;
                self.echo_definition("defmodule", &name);
                self.keep_module_text(items, pos, &name);
            }
        }
        Ok(())
    }

    /// A defmodule's text for `ppdefmodule`. Modules are in no module: it is kept
    /// under MAIN's index.
    fn keep_module_text(&mut self, items: &[Sexp], pos: Pos, name: &str) {
        let text = crate::rules::pretty::construct(&Sexp::List(items.to_vec(), pos), "");
        self.pretty
            .insert(super::pretty_key("defmodule", 0, name), text);
    }
}

/// The key a module's defglobal `name` is kept under: the name itself in MAIN, and
/// `M::name` in module M, so that two modules' globals of one name are apart while
/// a program of one module keys them as it names them.
pub(crate) fn global_key(templates: &Templates, module: usize, name: &str) -> Rc<str> {
    match module {
        0 => Rc::from(name),
        m => Rc::from(format!("{}::{name}", templates.modules[m].name)),
    }
}

/// The key of the defglobal `name` means in the current module: its own, or one
/// it imports ([`visible_in`]).
pub(crate) fn visible_global(
    globals: &[(Rc<str>, Expr, usize)],
    templates: &Templates,
    name: &str,
) -> Option<Rc<str>> {
    let defines = |module: usize| globals.iter().any(|(n, _, m)| *m == module && &**n == name);
    let module = visible_in(
        &templates.modules,
        templates.current,
        Some(Kind::Global),
        name,
        defines,
    )?;
    Some(global_key(templates, module, name))
}
