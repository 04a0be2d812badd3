; eval and build (an expression and a construct from a string, at run time), and the
; list-def* commands.
(defglobal ?*g* = 1 ?*h* = 2)
(deftemplate person (slot name))
(deffacts people (person (name a)))
(defrule r1 (person (name ?n)) => (printout t ?n crlf))
(defrule r2 (x) =>)
(deffunction twice (?x) (* 2 ?x))
