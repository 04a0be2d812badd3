; not, exists and forall around several conditional elements
(deftemplate task (slot id) (slot state (default open)))
(deftemplate part (slot task) (slot ok))

(defrule all-tasks-done
  (forall (task (id ?t)) (part (task ?t) (ok yes)) (checked ?t))
  =>
  (printout t "every task has a good, checked part" crlf))

(defrule no-bad-pair
  (phase check)
  (not (and (task (id ?t) (state open)) (part (task ?t) (ok no))))
  =>
  (printout t "no open task has a bad part" crlf))

(defrule some-checked-good
  (task (id ?t))
  (exists (part (task ?t) (ok yes)) (checked ?t))
  =>
  (printout t "task " ?t " has a checked good part" crlf))

(defrule nested
  (phase ?p)
  (not (and (task (id ?t))
            (not (and (part (task ?t) (ok ?o)) (test (neq ?o maybe))))))
  (test (neq ?p none))
  =>
  (printout t "phase " ?p ": every task has a decided part" crlf))

(defrule double-negation
  (not (not (and (checked ?x) (task (id ?x)))))
  =>
  (printout t "something checked is a task" crlf))

(defrule not-exists
  (phase ?)
  (not (exists (checked ?x) (part (task ?x) (ok no))))
  =>
  (printout t "nothing checked has a bad part" crlf))

(defrule exists-not
  (phase ?)
  (exists (not (and (checked ?) (checked ?))))
  =>
  (printout t "nothing is checked" crlf))

(defrule group-then-pattern
  (not (and (part (task ?t) (ok no)) (task (id ?t) (state open))))
  (task (id ?t) (state ?s))
  =>
  (printout t "after the group: task " ?t " " ?s crlf))

;; Rules whose groups share their joins; one pattern node told apart from
;; another only by the element its memory is hashed on (part ?t no, once
;; first in a group and once after a task) is its own alternative, in the
;; order the nodes were made.
(deftemplate order (slot id) (slot line))
(defrule line-free (order (line ?l)) (not (and (order (id ?o) (line ?l)) (hold ?o))) =>)
(defrule line-held (order (line ?l)) (exists (order (id ?o) (line ?l)) (hold ?o)) =>)
(defrule first-free (not (and (hold ?o) (order (id ?o)))) (order (id ?x)) =>)

;; A test first inside a group is a join of its own on the group's left token.
(defglobal ?*gates-on* = TRUE)
(defrule gate (order (id ?o)) (not (and (test (eq ?*gates-on* TRUE)) (hold ?o) (part (task ?o)))) =>)
(defrule big-order (order (id ?o)) (exists (test (> ?o 1)) (hold ?o)) =>)
