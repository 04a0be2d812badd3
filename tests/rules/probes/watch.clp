;;; CLIPS's trace lines for facts, activations and rule firings, with not,
;;; modify (a retract and a new fact) and retraction removing activations.
(deftemplate tp (slot a (default 4)) (multislot m) (slot s (default "x y")))
(defrule r10 (b ?x) (not (c ?x)) => (printout t r10 ?x crlf))
(defrule r12 ?f <- (b ?x) (c ?x) => (retract ?f))
(defrule r13 (declare (salience 5)) (b ?x&2|3) => )
(defrule r14 ?t <- (tp (a 4)) => (modify ?t (a 5) (m)))
(defrule e1 => (printout t e1 crlf))
(defrule e2 => (printout t e2 crlf))
