;; Truth maintenance probes: support, loss of support, several supports,
;; unconditional asserts, logical not, cascades, modify and the order in which
;; unsupported facts go.
(deftemplate item (slot name) (slot size))

(defrule derive-big
   (logical (item (name ?n) (size ?s&:(> ?s 10))))
   =>
   (assert (big ?n)))

(defrule derive-pair
   (logical (big ?a)
            (big ?b&:(neq ?a ?b)))
   =>
   (assert (pair ?a ?b))
   (assert (some-pair)))

(defrule nothing-blocks
   (logical (start) (not (blocker)))
   =>
   (assert (free)))

(defrule chain
   (logical (free))
   =>
   (assert (free-too))
   (assert (free-three)))

(defrule self-undermining
   (logical ?f <- (fragile))
   =>
   (retract ?f)
   (assert (never-there)))

(defrule also-said
   (said ?x)
   =>
   (assert (big ?x)))

(deffacts start
   (start)
   (item (name a) (size 20))
   (item (name b) (size 30))
   (item (name c) (size 5)))
