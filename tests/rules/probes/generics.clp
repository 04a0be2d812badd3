; Generic functions: methods ranked by their restrictions, queries,
; wildcards, the next method, and built-ins overloaded.

(defgeneric area "the area of a part's outline")

(defmethod area ((?r NUMBER))
   (* 3.0 ?r ?r))

(defmethod area ((?w NUMBER) (?h NUMBER))
   (* ?w ?h))

(defmethod area ((?w INTEGER) (?h INTEGER))
   (printout t "integer sides " ?w " x " ?h crlf)
   (call-next-method))

(defmethod area ((?shape SYMBOL (eq ?shape square)) (?side NUMBER))
   (* ?side ?side))

(defmethod area ((?shape SYMBOL) $?dims)
   (printout t "no formula for " ?shape " " (length$ ?dims) crlf)
   0)

; A wildcard whose every argument must be a positive number.
(defmethod total (($?parts NUMBER (> ?current-argument 0)))
   (bind ?sum 0)
   (progn$ (?p ?parts) (bind ?sum (+ ?sum ?p)))
   ?sum)

(defmethod total (($?parts))
   (printout t "total needs positive numbers" crlf)
   -1)

(defmethod describe ((?x INTEGER))
   (bind ?more (if (next-methodp) then (call-next-method) else ""))
   (str-cat "integer " ?more))

(defmethod describe ((?x NUMBER))
   (bind ?more (if (next-methodp) then (call-next-method) else ""))
   (str-cat "number " ?more))

(defmethod describe ((?x PRIMITIVE))
   "primitive")

(defmethod describe ((?x LEXEME) (?y LEXEME))
   (override-next-method (str-cat ?x ?y)))

(defmethod describe ((?x STRING))
   (str-cat "string " (call-next-method)))

(defmethod describe 20 ((?x SYMBOL STRING))
   (str-cat "lexeme " (call-next-method)))

; Built-ins overloaded: + joins strings and symbols, the rest is CLIPS's.
(defmethod + ((?a STRING) (?b STRING) $?rest)
   (str-cat ?a ?b (implode$ ?rest)))

(defmethod + ((?a SYMBOL) $?rest)
   (sym-cat ?a (implode$ ?rest)))

(deffunction plus-old (?a ?b) (+ ?a ?b))

(defmethod fact-weight ((?f FACT-ADDRESS))
   (fact-slot-value ?f weight))

(defmethod countdown ((?n INTEGER (> ?n 0)))
   (printout t ?n " ")
   (countdown (- ?n 1)))

(defmethod countdown ((?n INTEGER))
   (printout t "go" crlf))

(deftemplate part (slot name) (slot weight))

(deffacts parts
   (part (name bolt) (weight 2))
   (part (name plate) (weight 30)))

(defrule weigh
   ?p <- (part (name ?n) (weight ?w))
   =>
   (printout t ?n " weighs " (fact-weight ?p) ", described as " (describe ?w) crlf))
