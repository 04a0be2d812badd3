; CLIPS's extended math functions on ordinary arguments, printed with %.15g.
(deffunction show ($?xs) (printout t (implode$ $?xs) crlf))
(defrule go =>
  (show (cos 0.5) (sin 0.5) (tan 0.5) (acos 0.5) (asin 0.5) (atan 0.5))
  (show (cosh 0.5) (sinh 0.5) (tanh 0.5) (asinh 0.5) (acosh 1.5) (atanh 0.5))
  (show (sec 0.5) (csc 0.5) (cot 0.5) (asec 1.5) (acsc 1.5) (acot 0.5))
  (show (sech 0.5) (csch 0.5) (coth 0.5) (asech 0.5) (acsch 0.5) (acoth 1.5))
  (show (log10 1000) (deg-rad 180) (rad-deg (pi)) (deg-grad 90) (grad-deg 100) (atan 1))
  (show (exp 1) (log 10) (sqrt 2) (** 2 10) (cos 1) (atan 100)))
