; CLIPS's settings: without dynamic constraint checking (its default), a rule
; may assert a value its deftemplate does not allow; sequence operator
; recognition splices $?x into any call compiled while it is on.
(deftemplate p (slot a (type INTEGER)) (multislot b (type SYMBOL)))
(defrule r (go ?v) => (assert (p (a ?v) (b x y))))
(deffunction late ($?x) (create$ (length$ $?x) (nth$ 1 $?x)))
