;; Constructs and functions the module programs use: defglobals owned by a
;; module and imported by another, deffunction scope, switch, loop-for-count
;; ranges, format to nil, fact duplication and default-dynamic slots.
(defmodule MAIN (export defglobal count) (export deftemplate ?ALL))
(defglobal MAIN ?*count* = 0)
(deffunction MAIN::next-id () (bind ?*count* (+ ?*count* 1)) (sym-cat id- ?*count*))
(deffunction twice (?x) (bind ?y (* 2 ?x)) ?y)
(deffunction fact (?n) (if (<= ?n 1) then 1 else (* ?n (fact (- ?n 1)))))
(deftemplate item (slot id (default-dynamic (next-id))) (slot kind (default thing)))
(defmodule OTHER (import MAIN defglobal count) (import MAIN deftemplate item))
(defglobal OTHER ?*local* = 5)
(defrule OTHER::show
   (item (id ?id) (kind ?k))
   =>
   (printout t ?id " " ?k " count " ?*count* " local " ?*local* crlf))
(defrule MAIN::start
   =>
   (printout t (twice 4) " " (fact 5) crlf)
   (bind ?y 1)
   (printout t "y stays " ?y crlf)
   (loop-for-count (?i 3) do (printout t " a" ?i))
   (loop-for-count (?i 2 1) do (printout t " never"))
   (loop-for-count (?i (twice 1) (+ 1 3)) do
      (loop-for-count 2 do (printout t " b" ?i)))
   (printout t crlf)
   (foreach ?k (create$ 1 2 3 4)
      (switch (mod ?k 3)
         (case 0 then (printout t " zero"))
         (case 1 then (printout t " one"))))
   (printout t crlf)
   (bind ?s (format nil "%-5s|%3d|%6.2f" abc 7 3.14159))
   (printout t "[" ?s "] " (str-length ?s) crlf)
   (printout t (get-fact-duplication) crlf)
   (assert (item) (item (kind box)))
   (set-fact-duplication TRUE)
   (assert (pair 1) (pair 1))
   (set-fact-duplication FALSE)
   (assert (pair 1))
   (focus OTHER))
