; Constructs to delete by name, some of which CLIPS keeps: a deffunction
; another construct calls, one that deletes itself while it runs, a rule
; that deletes itself from its own actions, and a deffacts named *.
(deffunction f1 () 1)
(deffunction f2 () (f1))
(deffunction f3 () (undeffunction f3))
(defrule r1 (a) => (printout t "r1" crlf))
(defrule r2 (a) => (undefrule r2))
(defrule r3 (b ?x&:(> (f1) 0)) => (printout t "r3" crlf))
(deffacts d1 (a))
(deffacts d2 (b 1))
(deffacts *)
(defglobal ?*g* = 1)
(deftemplate t (slot s))
(defmodule FOO (export ?ALL))
(deffacts FOO::d3)
(deffunction FOO::f4 ())
