; Fact functions (fact-relation, fact-slot-names, fact-slot-value, get-fact-list, assert-string, load-facts) and setgen.
(deftemplate person (slot name) (multislot kids) (slot age (default 3)))
(deffacts d (person (name ann) (kids b c)) (color red green) (person (name bob)))
(defrule show
  ?f <- (person (name ?n))
  =>
  (printout t ?n ": " (fact-relation ?f) " " (fact-slot-names ?f) " " (fact-slot-value ?f kids) " " (fact-slot-value ?f age) " " (fact-index ?f) crlf))
(defrule ordered
  ?f <- (color $?)
  =>
  (printout t (fact-relation ?f) " " (fact-slot-names ?f) " " (fact-slot-value ?f implied) crlf))
(defrule names (declare (salience -1)) =>
  (printout t (gensym) " " (setgen 10) " " (gensym) " " (gensym*) crlf))
(defrule strings (declare (salience -2)) =>
  (printout t (assert-string "(color blue)") " " (assert-string "(person (name cy) (kids d))") crlf))
(defrule loaded (declare (salience -3)) =>
  (printout t (load-facts "people.clp") crlf))
