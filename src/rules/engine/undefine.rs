//! Deleting constructs by name, as CLIPS 6.30's `undefrule`, `undeffacts`,
//! `undeffunction`, `undefglobal` and `undeftemplate` do: `*` names every one
//! in the current module, an unknown name is PRNTUTIL1, and a construct CLIPS
//! keeps (a rule whose actions are running, a deffunction that is running or
//! that another construct calls, a defglobal a construct refers to, a
//! deftemplate with facts, patterns or asserts of it) is PRNTUTIL4.

use std::rc::Rc;

use rustc_hash::FxHashSet;

use super::Engine;
use crate::rules::analysis::{AlphaPart, Test};
use crate::rules::ast::Expr;
use crate::rules::error::{Result, RuleError};

fn cannot_find(kind: &str, name: &str) -> RuleError {
    RuleError::new("PRNTUTIL1", format!("Unable to find {kind} {name}."))
}

fn cannot_delete(kind: &str, name: &str) -> RuleError {
    RuleError::new("PRNTUTIL4", format!("Unable to delete {kind} {name}."))
}

impl Engine {
    /// `(undefrule name)`: its activations leave the agenda, and the joins
    /// only it used leave the network.
    pub(crate) fn undefrule(&mut self, name: &str) -> Result<()> {
        let names = self.named_for_deletion("defrule", name)?;
        if self.matching {
            return Err(cannot_delete("defrule", name));
        }
        let mut kept = false;
        let mut removed = FxHashSet::default();
        for n in names {
            let Some(&rule) = self.rule_ids.get(&n) else {
                continue;
            };
            if self.firing_rule == Some(rule) {
                kept = true;
                continue;
            }
            removed.insert(rule);
            self.forget_pretty("defrule", &n);
        }
        self.remove_rules(&removed);
        if kept {
            return Err(cannot_delete("defrule", name));
        }
        Ok(())
    }

    /// `(undeffacts name)`: the next reset asserts its facts no more, the
    /// built-in initial-fact's included.
    pub(crate) fn undeffacts(&mut self, name: &str) -> Result<()> {
        let names = self.named_for_deletion("deffacts", name)?;
        let module = self.templates.current;
        for n in &names {
            if &**n == "initial-fact" && module == 0 {
                self.initial_fact_deffacts = false;
            }
            self.forget_pretty("deffacts", n);
        }
        let names: FxHashSet<Rc<str>> = names.into_iter().collect();
        self.deffacts
            .retain(|(d, m, _)| !names.contains(d) || *m != module);
        Ok(())
    }

    /// `(undeffunction name)`. With `*`, the ones CLIPS must keep stay, with
    /// its warning instead of an error.
    pub(crate) fn undeffunction(&mut self, name: &str) -> Result<()> {
        let names = self.named_for_deletion("deffunction", name)?;
        let called = self.called_elsewhere(&names);
        let mut kept = Vec::new();
        let mut removed = FxHashSet::default();
        for n in &names {
            let Some(f) = self.functions.get(n) else {
                continue;
            };
            // A running call holds its own reference to the function.
            let running = Rc::strong_count(f) > 1;
            if running || called.contains(n) {
                kept.push(n.clone());
                continue;
            }
            self.functions.remove(n);
            self.forget_pretty("deffunction", n);
            removed.insert(n.clone());
        }
        self.function_order.retain(|(d, _)| !removed.contains(d));
        match kept.first() {
            None => Ok(()),
            Some(_) if name != "*" => Err(cannot_delete("deffunction", name)),
            Some(_) => {
                for n in kept {
                    let text = format!(
                        "[DFFNXFUN1] WARNING: Deffunction {n} only partially deleted due to usage by other constructs.\n"
                    );
                    self.router.io.write("werror", &text);
                }
                Ok(())
            }
        }
    }

    /// `(undefglobal name)`: gone with its value, unless a construct refers
    /// to it.
    pub(crate) fn undefglobal(&mut self, name: &str) -> Result<()> {
        let names = self.named_for_deletion("defglobal", name)?;
        let mut used = FxHashSet::default();
        self.visit_constructs(&[], &mut |e| {
            if let Expr::Global(g) = e {
                used.insert(g.clone());
            }
        });
        let module = self.templates.current;
        let mut kept = Vec::new();
        let mut removed = FxHashSet::default();
        for n in names {
            let key = super::modules::global_key(&self.templates, module, &n);
            if used.contains(&key) {
                kept.push(n);
                continue;
            }
            self.global_values.remove(&key);
            self.forget_pretty("defglobal", &n);
            removed.insert(n);
        }
        self.globals
            .retain(|(n, _, m)| !removed.contains(n) || *m != module);
        // CLIPS names each one it keeps.
        let Some(last) = kept.pop() else {
            return Ok(());
        };
        for n in kept {
            self.complain(cannot_delete("defglobal", &n))?;
        }
        Err(cannot_delete("defglobal", &last))
    }

    /// `(undeftemplate name)`: gone unless a fact, a rule's pattern, a deffacts
    /// or an assert in any construct uses it. The built-in initial-fact is
    /// used by the initial-fact deffacts while that exists.
    pub(crate) fn undeftemplate(&mut self, name: &str) -> Result<()> {
        let names = self.named_for_deletion("deftemplate", name)?;
        let module = self.templates.current;
        let mut used: FxHashSet<usize> = self.facts.values().map(|f| f.template).collect();
        for &rule in self.rule_ids.values() {
            for d in &self.rules[rule].disjuncts {
                used.extend(
                    d.conditions
                        .iter()
                        .filter_map(|c| c.alpha.as_ref())
                        .map(|a| a.template),
                );
            }
        }
        used.extend(
            self.deffacts
                .iter()
                .flat_map(|(_, _, specs)| specs)
                .map(|f| f.template),
        );
        self.visit_constructs(&[], &mut |e| {
            if let Expr::Assert(specs, _) = e {
                used.extend(specs.iter().map(|f| f.template));
            }
        });
        let mut kept = Vec::new();
        for n in names {
            let Some(id) = self.templates.own(&n) else {
                continue;
            };
            let initial = &*n == "initial-fact" && module == 0 && self.initial_fact_deffacts;
            if initial || used.contains(&id) {
                kept.push(n);
                continue;
            }
            self.templates.remove(id);
            self.forget_pretty("deftemplate", &n);
        }
        // As for defglobals, CLIPS names each one it keeps.
        let Some(last) = kept.pop() else {
            return Ok(());
        };
        for n in kept {
            self.complain(cannot_delete("deftemplate", &n))?;
        }
        Err(cannot_delete("deftemplate", &last))
    }

    /// The constructs of a kind in the current module that `name` names
    /// (`*`: all of them, unless one is named `*`), or CLIPS's error for a
    /// name it does not know.
    fn named_for_deletion(&self, kind: &str, name: &str) -> Result<Vec<Rc<str>>> {
        let all = self.construct_names(kind);
        let bare = super::split_name(name).1;
        match all.iter().find(|n| &***n == bare) {
            Some(n) => Ok(vec![n.clone()]),
            None if name == "*" => Ok(all),
            None => Err(cannot_find(kind, name)),
        }
    }

    /// The deffunctions that constructs other than the ones being deleted
    /// call: from a deffunction's or a method's body, or a rule's conditions
    /// or actions; one pass over them all.
    fn called_elsewhere(&self, deleted: &[Rc<str>]) -> FxHashSet<Rc<str>> {
        let mut called = FxHashSet::default();
        self.visit_constructs(deleted, &mut |e| {
            if let Expr::Call(call) = e {
                if call.user {
                    called.insert(call.name.clone());
                }
            }
        });
        called
    }

    /// Every expression of the deffunctions (but the `skipped` ones), the
    /// methods and the rules (conditions and actions), the outer first.
    fn visit_constructs(&self, skipped: &[Rc<str>], look: &mut dyn FnMut(&Expr)) {
        for (n, f) in &self.functions {
            if !skipped.contains(n) {
                f.body.iter().for_each(|e| e.visit(look));
            }
        }
        for g in self.generics.names().filter_map(|n| self.generics.get(n)) {
            for m in &g.methods {
                m.body.iter().for_each(|e| e.visit(look));
            }
        }
        for &rule in self.rule_ids.values() {
            for d in &self.rules[rule].disjuncts {
                d.rhs.iter().for_each(|e| e.visit(look));
                for c in &d.conditions {
                    c.tests.iter().for_each(|e| e.visit(look));
                    for t in c.elems.iter().filter_map(|e| e.test.as_ref()) {
                        test_exprs(t, look);
                    }
                    for part in c.alpha.iter().flat_map(|a| &a.parts) {
                        match part {
                            AlphaPart::Single(_, t) => t.iter().for_each(|t| test_exprs(t, look)),
                            AlphaPart::Multi(_, elems) => elems
                                .iter()
                                .filter_map(|e| e.1.as_ref())
                                .for_each(|t| test_exprs(t, look)),
                        }
                    }
                    for (_, t) in c.alpha.iter().flat_map(|a| &a.own) {
                        test_exprs(t, look);
                    }
                }
            }
        }
    }
}

/// Every expression of a constraint test, the outer first.
fn test_exprs(t: &Test, look: &mut dyn FnMut(&Expr)) {
    match t {
        Test::Literal(_) | Test::Var(_) => {}
        Test::Predicate(e) | Test::ReturnValue(e) => e.visit(look),
        Test::Not(t) => test_exprs(t, look),
        Test::And(ts) | Test::Or(ts) => ts.iter().for_each(|t| test_exprs(t, look)),
    }
}
