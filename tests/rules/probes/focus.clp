;; The focus stack: auto-focus during reset, focus of the module on top, the
;; current module while firing and after, clear-focus-stack.
(defmodule MAIN (export ?ALL))
(deftemplate t (slot a))
(defmodule A (import MAIN ?ALL))
(defrule a1 (declare (auto-focus TRUE)) (t (a ?x)) => (printout t "a1 " ?x " " (get-current-module) crlf) (if (< ?x 4) then (assert (t (a (+ ?x 1))))) (if (< ?x 3) then (focus A)))
(defmodule B (import MAIN ?ALL))
(defrule b1 (declare (auto-focus TRUE)) (t (a 2)) => (printout t "b1 " (get-current-module) crlf) (focus A B))
(deffacts B::bf (q))
(deffacts MAIN::mf (t (a 1)))
(deffacts B::bf2 (r))
(defmodule C)
