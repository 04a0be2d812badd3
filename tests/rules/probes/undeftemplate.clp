; undeftemplate deletes a deftemplate that nothing uses: not a fact of it, a
; rule's pattern, a deffacts, nor an assert in a rule or a deffunction.
(deftemplate unused (slot a))
(deftemplate in-rule (slot b))
(deftemplate in-facts (slot c))
(deftemplate in-function (slot d))
(deftemplate in-action (slot e))
(deftemplate with-fact (slot f))
(defrule uses (in-rule (b ?x)) => (assert (in-action (e ?x))))
(deffacts some (in-facts (c 1)))
(deffunction make () (assert (in-function (d 2))))
