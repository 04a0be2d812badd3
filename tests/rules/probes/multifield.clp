; Multifield constraints on a repeated multifield variable (CLIPS's mfvmatch suite,
; rule mfvtest8): `~$?x` is a multifield field unequal to $?x.
(deffacts f (factoid d a b) (factoid d a a) (factoid d a b c) (factoid d) (factoid d x y x y))
(defrule unequal-halves (factoid d $?x ~$?x) => (printout t "x = " ?x crlf))
(defrule unequal-bound (factoid d $?x $?y&~$?x) => (printout t ?x " / " ?y crlf))
