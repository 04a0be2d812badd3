; watch and unwatch called from a rule's actions and from a deffunction.
(deffunction quiet () (unwatch facts) (unwatch rules))
(defrule a (go) => (watch facts) (watch rules) (assert (x 1)))
(defrule b (x 1) => (quiet) (assert (y 2)))
(defrule c (y 2) => (assert (z 3)) (watch activations))
(defrule d (z 3) => (printout t done crlf))
