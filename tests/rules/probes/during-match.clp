; Functions a pattern calls may not change the facts or the rules while a
; fact goes through the network: CLIPS refuses with FACTMNGR1/2 and
; PRNTUTIL4, build returns FALSE, and matching goes on.
(deftemplate item (slot n) (slot s (default 0)))
(deffunction add-one () (assert (extra)) TRUE)
(deffunction drop-one () (retract 1) (retract 99) TRUE)
(deffunction drop-rule () (undefrule watcher) TRUE)
(deffunction make-rule () (printout t "build " (build "(defrule late (extra) =>)") crlf) TRUE)
(deffunction bump (?f) (modify ?f (s 2)) (duplicate ?f (n 9)) TRUE)
(deffacts start (a 1) (b 1) (b 2) (item (n 1)) (item (n 2)))
(defrule watcher (a ?x) (b ?y&:(add-one)&:(drop-one)) =>
   (printout t "watcher " ?x " " ?y crlf))
(defrule dropper (b ?y&:(drop-rule)) => (printout t "dropper " ?y crlf))
(defrule maker (b ?y&:(make-rule)) => (printout t "maker " ?y crlf))
(defrule bumper ?f <- (item (n ?n)) (test (bump ?f)) => (printout t "bumper " ?n crlf))
