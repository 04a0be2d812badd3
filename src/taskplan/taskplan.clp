;;; asmplan's task-level planner: the knowledge base of Mishra et al. (2018),
;;; section 3.2, Fig. 5, 6 and 8, as an ordinary CLIPS 6.30 program.
;;;
;;; Facts (asmplan taskplan --emit-facts prints them for a product and sequence):
;;;   (component ...)        one per part, Fig. 6a's template, extended
;;;   (assembly_method ...)  robotic, manual or hybrid per component
;;;   (sequence (in_order_of ...)) the assembly sequence
;;; Every printed line is also asserted as a (step ...) fact, which asmplan
;;; reads back into plan.json; CLIPS prints the same text.

(deftemplate component
   (slot id (type INTEGER))
   (slot name (type SYMBOL))
   (slot kind (type SYMBOL) (allowed-symbols functional_part fastener))
   (slot count (type INTEGER) (default 1))
   (slot direction (type SYMBOL))
   (slot tool (type INTEGER))
   (slot thread (type SYMBOL) (allowed-symbols FALSE TRUE))
   (slot requirement (type SYMBOL) (default none))
   (multislot after)
   (multislot contacts))

(deftemplate assembly_method
   (slot component (type INTEGER))
   (slot method (type SYMBOL) (allowed-symbols robotic manual hybrid)))

(deftemplate sequence
   (multislot in_order_of))

;;; The component being planned now, the block it opens, and the tool and
;;; direction the previous block left the cell with.
(deftemplate current
   (slot component)
   (slot block)
   (slot previous_tool)
   (slot direction))

(deftemplate placed
   (slot component)
   (slot block)
   (slot tool)
   (slot direction))

(deftemplate step
   (slot index)
   (slot block)
   (slot component)
   (slot action)
   (slot text))

(defglobal ?*steps* = 0)

;;; Print one line of the plan and record it as a step.
(deffunction step (?block ?id ?action ?text)
   (bind ?*steps* (+ ?*steps* 1))
   (printout t ?text crlf)
   (assert (step (index ?*steps*) (block ?block) (component ?id)
                 (action ?action) (text ?text))))

(deffunction label (?name ?id)
   (str-cat ?name "(" ?id ")"))

;;; ---------------------------------------------------------------- blocks

(defrule rule_1a "The first component: the first block of Fig. 8."
   (sequence (in_order_of ?id $?))
   (component (id ?id) (name ?name) (tool ?tool) (direction ?dir))
   =>
   (step 1 ?id block (str-cat "block 1: " (label ?name ?id)))
   (step 1 ?id take_tool (str-cat "take gripper " ?tool " from the tool rack"))
   (assert (current (component ?id) (block 1) (previous_tool ?tool)
                    (direction ?dir))))

(defrule rule_3a "The next component, in the direction of the previous one."
   (sequence (in_order_of $? ?prev ?id $?))
   (placed (component ?prev) (block ?b) (tool ?tool) (direction ?dir))
   (component (id ?id) (name ?name) (direction ?dir))
   =>
   (bind ?block (+ ?b 1))
   (step ?block ?id block (str-cat "block " ?block ": " (label ?name ?id)))
   (assert (current (component ?id) (block ?block) (previous_tool ?tool)
                    (direction ?dir))))

(defrule rule_3b "The next component, in another direction: reorient first."
   (sequence (in_order_of $? ?prev ?id $?))
   (placed (component ?prev) (block ?b) (tool ?tool) (direction ?dir))
   (component (id ?id) (name ?name) (direction ?new&~?dir))
   =>
   (bind ?block (+ ?b 1))
   (step ?block ?id block (str-cat "block " ?block ": " (label ?name ?id)))
   (step ?block ?id reorient
         (str-cat "reorient the assembly from " ?dir " to " ?new " insertion"))
   (assert (current (component ?id) (block ?block) (previous_tool ?tool)
                    (direction ?new))))

(defrule tool_change "The component needs another gripper."
   (declare (salience 20))
   (current (component ?id) (block ?block) (previous_tool ?old))
   (component (id ?id) (tool ?tool&~?old))
   =>
   (step ?block ?id return_tool (str-cat "return gripper " ?old " to the tool rack"))
   (step ?block ?id take_tool (str-cat "take gripper " ?tool " from the tool rack")))

;;; ---------------------------------------------------------------- methods

(defrule robotic_part "A functional part the robot places on its own."
   (declare (salience 10))
   (current (component ?id) (block ?block))
   (component (id ?id) (name ?name) (kind functional_part) (thread FALSE)
              (direction ?dir) (tool ?tool))
   (assembly_method (component ?id) (method robotic))
   =>
   (step ?block ?id locate (str-cat "obtain coordinates of " (label ?name ?id) " by vision"))
   (step ?block ?id pick (str-cat "move to " (label ?name ?id) " and grasp it with gripper " ?tool))
   (step ?block ?id locate_place
         (str-cat "obtain coordinates on assembly jig where " ?name " is to be placed"))
   (step ?block ?id place (str-cat "insert " (label ?name ?id) " along " ?dir " and release it")))

(defrule robotic_threaded "A fastener or threaded part: the screwing tool drives it."
   (declare (salience 10))
   (current (component ?id) (block ?block))
   (or (component (id ?id) (name ?name) (kind fastener) (direction ?dir) (tool ?tool))
       (component (id ?id) (name ?name) (kind functional_part) (thread TRUE)
                  (direction ?dir) (tool ?tool)))
   (assembly_method (component ?id) (method robotic))
   =>
   (step ?block ?id locate (str-cat "obtain coordinates of " (label ?name ?id) " by vision"))
   (step ?block ?id pick (str-cat "move to " (label ?name ?id) " and grasp it with gripper " ?tool))
   (step ?block ?id locate_place
         (str-cat "obtain coordinates on assembly jig where " ?name " is to be placed"))
   (step ?block ?id place (str-cat "align " (label ?name ?id) " along " ?dir))
   (step ?block ?id take_screwdriver "take the screwing tool")
   (step ?block ?id screw (str-cat "screw " (label ?name ?id) " home along " ?dir))
   (step ?block ?id return_screwdriver "return the screwing tool"))

(defrule manual_part "The operator assembles the component."
   (declare (salience 10))
   (current (component ?id) (block ?block))
   (component (id ?id) (name ?name) (direction ?dir))
   (assembly_method (component ?id) (method manual))
   =>
   (step ?block ?id operator
         (str-cat "operator: assemble " (label ?name ?id) " along " ?dir " by hand"))
   (step ?block ?id confirm "operator: confirm the step to continue"))

(defrule hybrid_part "The robot places the component, the operator fixes it."
   (declare (salience 10))
   (current (component ?id) (block ?block))
   (component (id ?id) (name ?name) (direction ?dir) (tool ?tool))
   (assembly_method (component ?id) (method hybrid))
   =>
   (step ?block ?id locate (str-cat "obtain coordinates of " (label ?name ?id) " by vision"))
   (step ?block ?id pick (str-cat "move to " (label ?name ?id) " and grasp it with gripper " ?tool))
   (step ?block ?id locate_place
         (str-cat "obtain coordinates on assembly jig where " ?name " is to be placed"))
   (step ?block ?id place (str-cat "hold " (label ?name ?id) " in place along " ?dir))
   (step ?block ?id operator (str-cat "operator: fix " (label ?name ?id) " and confirm")))

(defrule repeat_count "Several pieces of one part: the REPEAT line of Fig. 8."
   (declare (salience 5))
   (current (component ?id) (block ?block))
   (component (id ?id) (name ?name) (count ?n&:(> ?n 1)))
   =>
   (step ?block ?id repeat
         (str-cat "REPEAT block " ?block " for the other " (- ?n 1) " pieces of " ?name)))

(defrule block_done "The block is planned: the component counts as placed."
   ?c <- (current (component ?id) (block ?block) (direction ?dir))
   (component (id ?id) (tool ?tool))
   =>
   (retract ?c)
   (assert (placed (component ?id) (block ?block) (tool ?tool) (direction ?dir))))

(defrule plan_done "The last component is placed: put the gripper back."
   (declare (salience -10))
   (sequence (in_order_of $? ?last))
   (placed (component ?last) (block ?block) (tool ?tool))
   =>
   (step (+ ?block 1) 0 return_tool (str-cat "return gripper " ?tool " to the tool rack"))
   (step (+ ?block 1) 0 done "assembly complete"))
