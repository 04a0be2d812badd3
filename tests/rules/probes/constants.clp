;;; Many rules testing one changing fact against constants, the pattern of
;;; the "constants" benchmarks: a literal (c), a predicate on the slot's own
;;; variable (p) and a test CE (t). The matcher indexes alpha nodes by their
;;; constants and runs own-variable predicates on the alpha node; the order
;;; rules fire in shows that a fact still visits exactly the nodes it matches,
;;; newest first.
(deftemplate data (slot index) (slot value) (slot kind (default c)) (multislot tags))
(deffacts start (data (index 60) (value 60)))
(defrule loop
  (declare (salience 1))
  ?f <- (data (index ?i&~0))
  =>
  (modify ?f (index (- ?i 1)) (value (mod (* ?i 7) 13))
             (kind (nth$ (+ 1 (mod ?i 3)) (create$ c p t)))
             (tags (mod ?i 4) (mod ?i 5))))
(defrule c-3 (data (value 3)) => (printout t "c-3" crlf))
(defrule c-5 (data (value 5)) => (printout t "c-5" crlf))
(defrule c-5-again (data (value 5)) => (printout t "c-5-again" crlf))
(defrule c-5-p (data (value 5) (kind p)) => (printout t "c-5-p" crlf))
(defrule c-kind-t (data (kind t) (value ?v)) => (printout t "c-kind-t " ?v crlf))
(defrule c-not-5 (data (index ?i&:(< ?i 8)) (value ~5)) => (printout t "c-not-5 " ?i crlf))
(defrule c-2-or-9 (data (value 2|9)) => (printout t "c-2-or-9" crlf))
(defrule c-float (data (value 3.0)) => (printout t "c-float never" crlf))
(defrule c-string (data (value "3")) => (printout t "c-string never" crlf))
(defrule c-tag (data (tags 1 $?)) => (printout t "c-tag 1" crlf))
(defrule c-tag-2 (data (tags ? 2)) => (printout t "c-tag ? 2" crlf))
(defrule c-tag-end (data (tags $? 3)) => (printout t "c-tag $? 3" crlf))
(defrule p-4 (data (value ?x&:(eq ?x 4))) => (printout t "p-4" crlf))
(defrule p-big (data (value ?x&:(> ?x 10))) => (printout t "p-big " ?x crlf))
(defrule p-same (data (index ?x) (value ?x)) => (printout t "p-same " ?x crlf))
(defrule p-sum (data (index ?i) (value ?v&:(= (+ ?i ?v) 20))) => (printout t "p-sum " ?i crlf))
(defrule t-6 (data (value ?x)) (test (eq ?x 6)) => (printout t "t-6" crlf))
(defrule t-odd (data (value ?x)) (test (= (mod ?x 2) 1)) (test (< ?x 4)) => (printout t "t-odd " ?x crlf))
(defrule pair (pair ?x ?x) => (printout t "pair " ?x crlf))
(defrule pair-1 (pair 1 ?) => (printout t "pair 1" crlf))
(defrule pair-any (pair ?a ?b&:(> ?b ?a)) => (printout t "pair up " ?a " " ?b crlf))
(deffacts pairs (pair 1 1) (pair 1 2) (pair 2 2) (pair 3 1) (pair 1))
;; The order one fact reaches patterns that share their first tests (CLIPS's
;; pattern network: newest alternative first, a pattern before the longer
;; ones below it; no node for a slot without a test or a bare `$?`).
(deftemplate data2 (slot index) (slot value) (slot kind) (multislot tags))
(defrule s1 (data2 (value 5)) => (printout t "s1" crlf))
(defrule s2 (data2) => (printout t "s2" crlf))
(defrule s3 (data2 (index 1)) => (printout t "s3" crlf))
(defrule s4 (data2 (index ?i)) => (printout t "s4" crlf))
(defrule s5 (data2 (tags $?)) => (printout t "s5" crlf))
(defrule s6 (data2 (tags 1 $?)) => (printout t "s6" crlf))
(defrule s7 (data2 (tags 1 2)) => (printout t "s7" crlf))
(defrule s8 (data2 (tags ?x&:(> ?x 0) $?)) => (printout t "s8" crlf))
(defrule s9 (data2 (value 5) (tags $? 2)) => (printout t "s9" crlf))
(defrule s10 (data2 (value 5) (kind p)) => (printout t "s10" crlf))
(defrule s11 (data2 (index ?i) (value 5) (kind ?)) => (printout t "s11 " ?i crlf))
