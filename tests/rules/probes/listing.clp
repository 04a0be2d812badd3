;;; The list-def* commands and agenda for one module, the current one or
;;; every module (`*`, each under its name); deffunctions and defglobals
;;; belong to the module they were defined in.
(defrule r1 =>)
(deftemplate t1 (slot a))
(deffunction f1 () 1)
(defglobal ?*g1* = 1)
(defmodule B (export ?ALL))
(defrule r2 =>)
(defrule r3 (x) =>)
(deftemplate t2 (slot a))
(deffacts f2 (x))
(deffunction f2 () 2)
(defglobal ?*g2* = 2)
