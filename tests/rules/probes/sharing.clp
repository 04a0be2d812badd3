;;; Join sharing (+j new, =j shared) and the order activations fire in:
;;; a memory feeds its newest join first; one fact matching a multifield
;;; pattern several ways fires leftmost-shortest first.
(deftemplate t1 (slot a) (slot b))
(defrule r1 (a ?x) (b ?x) => (printout t "r1 " ?x crlf))
(defrule r2 (a ?x) (b ?x) (c ?x) => (printout t "r2 " ?x crlf))
(defrule r3 (a ?y) (b ?y) (c ?y) => (printout t "r3 " ?y crlf))
(defrule r4 (a ?x) (test (> ?x 1)) => (printout t "r4 " ?x crlf))
(defrule r5 (not (a ?x)) => (printout t "r5" crlf))
(defrule r6 (a ?x) (not (b ?x)) (exists (c ?x)) => (printout t "r6 " ?x crlf))
(defrule r7 (or (a ?x) (b ?x)) => (printout t "r7 " ?x crlf))
(defrule r8 ?f <- (t1 (a 1) (b ?b)) => (printout t "r8 " ?b crlf))
(defrule r9 (a $? ?x $?) => (printout t "r9 " ?x crlf))
(defrule r10 (a $?x ?y $?z) => (printout t "r10 " ?x " " ?y " " ?z crlf))
(deffacts f (a 1) (b 1) (c 1) (a 2 3 4) (t1 (a 1) (b 2)))
