;; `or` inside `exists`, and inside `not (exists ...)`: one match per left token
;; whichever alternative holds, with `or` of a conjunction among them.
(defrule any-colour (item ?i) (exists (or (red ?i) (blue ?i)))
   => (printout t "item " ?i " is coloured" crlf))
(defrule any-pair (exists (or (and (a ?x) (b ?x)) (c)))
   => (printout t "pair or c" crlf))
(defrule no-colour (item ?i) (not (exists (or (red ?i) (blue ?i))))
   => (printout t "item " ?i " has no colour" crlf))
(deffacts start (item 1) (item 2) (item 3) (red 1) (blue 1) (blue 2) (a 5) (b 5) (c))
