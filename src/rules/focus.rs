//! The focus stack (CLIPS engine.c): the module on top fires its agenda; when
//! that agenda is empty the module is popped. `focus` pushes (a module already
//! on top is not pushed again), auto-focus rules push their module when they are
//! activated, `return` in a rule's RHS removes the rule's module, and `reset`
//! leaves MAIN alone on the stack. The current module follows the top. This
//! is the stack alone; the engine's focus commands change it and, under
//! `(watch focus)`, print each change as CLIPS prints it.

/// The focus stack, top last, and whether the firing rule's RHS has said
/// `return`.
#[derive(Debug, Default)]
pub struct FocusStack {
    stack: Vec<usize>,
    /// Set by `return` in a rule's RHS: the rule's module loses the focus.
    pub returned: bool,
}

impl FocusStack {
    /// MAIN alone, as a new engine starts.
    pub fn main() -> FocusStack {
        FocusStack {
            stack: vec![0],
            returned: false,
        }
    }

    /// The module on top.
    #[inline]
    pub fn top(&self) -> Option<usize> {
        self.stack.last().copied()
    }

    #[inline]
    pub fn is_empty(&self) -> bool {
        self.stack.is_empty()
    }

    /// The modules, top first.
    #[inline]
    pub fn top_first(&self) -> impl Iterator<Item = usize> + '_ {
        self.stack.iter().rev().copied()
    }

    /// Pushes a module unless it is on top already; when pushed, the module it
    /// covers (None on an empty stack).
    #[inline]
    pub fn push(&mut self, module: usize) -> Option<Option<usize>> {
        if self.top() == Some(module) {
            return None;
        }
        let from = self.top();
        self.stack.push(module);
        Some(from)
    }

    #[inline]
    pub fn pop(&mut self) -> Option<usize> {
        self.stack.pop()
    }

    /// Takes a module's topmost entry off the stack; whether it was there.
    pub fn remove(&mut self, module: usize) -> bool {
        match self.stack.iter().rposition(|&m| m == module) {
            Some(at) => {
                self.stack.remove(at);
                true
            }
            None => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_module_on_top_is_not_pushed_again_and_remove_takes_the_topmost() {
        let mut f = FocusStack::default();
        assert_eq!(f.push(0), Some(None));
        assert_eq!(f.push(0), None);
        assert_eq!(f.push(1), Some(Some(0)));
        assert_eq!(f.push(0), Some(Some(1)));
        assert!(f.remove(0));
        assert_eq!(f.top_first().collect::<Vec<_>>(), [1, 0]);
        assert!(!f.remove(2));
        assert_eq!(f.pop(), Some(1));
        assert_eq!(f.top(), Some(0));
    }
}
