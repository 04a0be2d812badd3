; Conflict resolution strategies (set-strategy, get-strategy), variables that end
; at `<` (?f<-(pattern)), halt finishing its rule's actions, and a reset called
; while a reset runs (a deffacts value =(reset)), as CLIPS 6.30 does them.
(deftemplate item (slot n))
(deffacts items (item (n 1)) (item (n 2)) (item (n 3)) (token =(reset)))
(defrule take ?f<-(item (n ?x)) => (printout t "take " ?x crlf) (retract ?f))
(defrule take-big (declare (salience 5)) ?f <-(item (n ?x&:(> ?x 2))) (not (done))
   => (printout t "big first " ?x crlf) (assert (done)))
(defrule stop (stop) => (printout t "halting" crlf) (halt) (printout t "after halt" crlf) (assert (later)))
(defrule later (later) => (printout t "later fires on the next run" crlf))
