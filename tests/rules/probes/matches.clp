;;; matches: each pattern's facts, the partial matches of CEs 1 to k, and
;;; the rule's activations, verbose and succinct, with the totals it
;;; returns. A first test CE and an empty left-hand side match once, as *.
(deftemplate b (slot x))
(defrule pair (a ?x) (b (x ?y)) (test (> ?y ?x)) =>)
(defrule one (a ?x) (b (x ?x)) (not (c ?x)) =>)
(defrule gate (test (> 2 1)) (a ?x) =>)
(defrule empty =>)
(defrule some (a ?x) (exists (c ?)) =>)
(defrule either (or (a ?x) (b (x ?x))) (d) =>)
;;; CEs of one pattern in a run are named first - last, beside a CE of
;;; several patterns: 1 (P1) - 2 (P2) , 3 (P3 - P4).
(defrule grouped (a ?x) (d) (forall (c ?y) (a ?y)) =>)
(defrule split (forall (c ?y) (a ?y)) (a ?x) (d) =>)
