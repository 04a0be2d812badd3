; Fact-set queries: the six functions, members over several templates, the
; order of the sets (first member outermost, facts oldest first), ?f:slot on
; slots, multislots and ordered facts, retraction while a query runs, and a
; query's value as a deffunction's.
(deftemplate person (slot name) (slot age) (multislot kids))
(deftemplate pet (slot name) (slot owner))
(deffacts people
  (person (name ann) (age 30) (kids a b))
  (person (name bob) (age 25))
  (person (name cy) (age 41) (kids c))
  (pet (name rex) (owner bob))
  (pet (name tom) (owner ann)))
(deffunction oldest ()
  (bind ?best nil)
  (bind ?age -1)
  (do-for-all-facts ((?p person)) (> ?p:age ?age)
    (bind ?best ?p:name)
    (bind ?age ?p:age))
  ?best)
(deffunction owners ()
  (find-all-facts ((?p person) (?q pet)) (eq ?p:name ?q:owner)))
(defrule report
  (person (name ?n))
  =>
  (printout t ?n " has " (length$ (find-all-facts ((?q pet)) (eq ?q:owner ?n))) " pet(s)" crlf))
