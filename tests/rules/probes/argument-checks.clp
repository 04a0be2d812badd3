; Calls CLIPS 6.30 refuses as it reads them, by the counts and the types its
; built-ins declare: a constant, or a call whose declared return type cannot
; be the argument the function wants. A variable may hold anything, so it
; passes until the call runs. Unknown modules are named as CLIPS names them.
(deffunction bad-count () (numberp 1 2))
(deffunction bad-type () (evenp "two"))
(deffunction bad-return () (abs (create$ 1)))
(deffunction later (?x) (evenp ?x))
(deffunction fine () (+ (str-length "abc") (abs -2) (length$ (create$ a b))))
(defrule NOWHERE::r =>)
(defrule r (go) => (focus NOWHERE))
(deftemplate NOWHERE::t (slot a))
