;; Error recovery in a file given to load: after an error CLIPS passes over
;; what follows, up to the next construct.
(deftemplate item (slot name) (slot weight (type NUMBER)))
(defrule heavy (item (name ?n) (weight ?w&:(> ?w 10))) => (printout t ?n " is heavy" crlf))
)
stray (words here)
(defrule no-arrow (item (name ?n)) (printout t ?n crlf))
(printout t "a command in a loaded file" crlf)
(deffacts items (item (name box) (weight 12)) (item (name pin) (weight 1)))
(defrule unknown (item (name ?n)) => (weigh ?n))
(deftemplate broken (slot a) (slut b))
(defrule light (item (name ?n) (weight ?w&:(<= ?w 10))) => (printout t ?n " is light" crlf))
(deffunction show (?x) (printout t ?x crlf) (undefined-helper ?x))
(defrule last (item (name box)) => (printout t "done" crlf))
