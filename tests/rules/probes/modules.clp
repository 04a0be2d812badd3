;; Modules: transitive import through export ?ALL, deffacts order by module,
;; (facts) per module, auto-focus, focus, pop-focus, return, get-focus.
(defmodule MAIN (export ?ALL))
(deftemplate MAIN::t (slot a))
(deffacts MAIN::f1 (t (a 1)) (x 1))
(defmodule A (import MAIN ?ALL) (export ?ALL))
(deftemplate A::u (slot b))
(deffacts A::fa (u (b 2)) (y 2))
(defmodule B (import A ?ALL))
(deffacts MAIN::f2 (x 3))
(defrule B::rb (declare (auto-focus TRUE)) (t (a ?x)) => (printout t "rb " ?x crlf) (printout t (get-focus) crlf) (pop-focus) (printout t "after pop" crlf))
(defrule A::ra (u (b ?x)) => (printout t "ra " ?x crlf) (return) (printout t "not here" crlf))
(defrule MAIN::rm (x ?x) => (printout t "rm " ?x crlf) (focus A B))
(defrule rm2 (x ?x) => (printout t "rm2 " ?x " " (get-current-module) crlf))
