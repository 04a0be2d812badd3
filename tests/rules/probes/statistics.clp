;;; (watch statistics): rules fired, and the mean and maximum numbers of
;;; facts and activations over the run, counted at its start and after each
;;; firing; halt and (run N) end a run too.
(defmodule MAIN (export ?ALL))
(defrule grow (x ?n&:(< ?n 5)) => (assert (x (+ ?n 1))))
(defrule fan (x 5) => (assert (y 1) (y 2) (y 3)))
(defrule drop ?f <- (y ?) => (retract ?f))
(defrule stop (y 2) (not (x 9)) => (assert (x 9)) (halt))
(defmodule OTHER (import MAIN ?ALL))
(defrule other (y ?n) => (printout t "other " ?n crlf))
