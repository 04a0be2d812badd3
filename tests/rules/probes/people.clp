; Facts for load-facts in the facts probe (a data file, not a program).
(person (name dee) (kids e f))
(color yellow) ; a comment between facts
(person (name eve))
