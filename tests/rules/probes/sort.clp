; sort: a stable merge sort by a built-in or a deffunction; multifields are spread.
(deffunction by-length (?a ?b) (> (str-length ?a) (str-length ?b)))
(defrule go =>
  (printout t (sort > 4 2 9 1 2) crlf)
  (printout t (sort < (create$ 4 2) 9 (create$ 1 2)) crlf)
  (printout t (sort by-length "ccc" "a" "bb" "dd" "e") crlf)
  (printout t (sort > ) crlf))
