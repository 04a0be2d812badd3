;; The order a retraction deletes partial matches in: a fact in two pattern
;; nodes (one hashed on ?x), several joins below each (watch activations).
(defrule p1 (a ?x) (b ?x) =>)
(defrule p2 (b ?x) (a ?x) =>)
(defrule p3 (b ?x) =>)
(defrule p4 (c) (b ?x) (a ?x) =>)
