;;; Joins on `?x&?a|?b` (one left slot of several) and hashed joins under
;;; churn: the order of activations must be CLIPS's.
(deftemplate cell (slot id) (slot v) (slot row))
(deffacts start
   (pair 1 2) (pair 3 1) (pair 2 2)
   (cell (id 1) (v a) (row 1)) (cell (id 2) (v b) (row 1)) (cell (id 3) (v c) (row 2))
   (cell (id 2) (v d) (row 2)) (cell (id 1) (v e) (row 2)) (cell (id 4) (v f) (row 1))
   (mark 2))
(defrule either
   (pair ?a ?b)
   (cell (id ?id&?a|?b) (v ?v))
   =>
   (printout t "either " ?a " " ?b " " ?id " " ?v crlf))
(defrule either-in-row
   (pair ?a ?b)
   (cell (id ?a) (row ?r))
   (cell (id ?b|?a) (row ?r) (v ?v))
   =>
   (printout t "in-row " ?a " " ?b " " ?r " " ?v crlf))
(defrule no-mark
   (pair ?a ?b)
   (not (mark ?a|?b))
   =>
   (printout t "no-mark " ?a " " ?b crlf))
(defrule some-cell
   (pair ?a ?b)
   (exists (cell (id ~?a&?b|?a) (v ~a)))
   =>
   (printout t "some-cell " ?a " " ?b crlf))
(defrule churn
   ?m <- (mark ?n&:(< ?n 40))
   =>
   (retract ?m)
   (assert (cell (id (mod ?n 5)) (v (sym-cat x ?n)) (row (mod ?n 3))))
   (assert (pair (mod ?n 4) (mod (+ ?n 1) 5)))
   (assert (mark (+ ?n 3))))
(defrule prune
   (declare (salience -10))
   ?c <- (cell (id ?i) (v ?v&~a&~b))
   (pair ?i ?)
   =>
   (retract ?c)
   (printout t "prune " ?i " " ?v crlf))
(defrule chain
   (pair ?a ?b)
   (pair ?b ?c)
   (cell (id ?c|?a) (v ?v))
   =>
   (printout t "chain " ?a " " ?b " " ?c " " ?v crlf))
(defrule drop-pair
   (declare (salience -20))
   ?p <- (pair ?x ?y&:(>= ?y ?x))
   =>
   (retract ?p))
(defrule compare-in-place
   (declare (salience 5))
   (cell (id ?i&:(> ?i 1.5)) (v ?v&:(neq ?v a)) (row ?r&:(<= ?r 1)))
   (pair ?a&:(< ?a ?i) ?b&:(<> ?b ?a))
   =>
   (printout t "compare " ?i " " ?v " " ?r " " ?a " " ?b crlf))
