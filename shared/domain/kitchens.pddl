; The symbolic domain of the Kitchens problem sets: pick, place and pull, as fridges.pddl,
; with what a kitchen adds on top of it:
; - (covers ?l ?r): a lid lies on the pot whose inside is ?r, and (covered ?r) while it
;   does; the lid is picked from the pot it covers (and, being `left` there, never put
;   back). Putting into a covered pot is optimistic, as doors are: the refiner's cover check
;   (services/planner/refinement/covered.py) finds the lid in the way. Taking out of one
;   is not: nothing comes out but the lid. Every plan of pot-to-storage starts with that
;   pick, and optimistic there K*'s first 300 plans were all ones that leave the lid on
;   (every order of counters and doors after it): the plans that take it off came later;
; - (crowded ?r): the sink holds more than two objects, or the pot anything; nothing more
;   goes in until one is taken out (the sets never put more than three in a sink or one
;   in a pot, so one pick clears it; taking the lid off clears nothing). This stays
;   symbolic: the basins hold a fourth item geometrically, and left to geometry a pot's
;   room floods K*'s plans with ones that leave the object in (each lid place a new try);
; - (fronted ?r): a storage space entered through its front (a cabinet's, a fridge's), where
;   a hand holding an item from above cannot go: a lid (top-only: it is only ever held by
;   its knob), or an item taken out of a basin or a pot (open-top: picking from one
;   makes it in-open, the hand came down into it) until it is put down somewhere else and
;   taken again, from the side; an item on a counter that no side grasp carries through a
;   front from where it stands (`grasp_fit.py`) starts in-open too;
; - goals on two objects at once (the goal guard, as in the Fridges: the first goal still
;   unachieved, or the second with the first achieved, so one binding holds at a time);
; - each disjunction's cases exclude each other (a place into a fronted space says so),
;   so no two grounded operators of one action apply in the same state: K* would find a
;   plan once per applicable copy.
; Doors stay optimistic, as in the Fridges: pulling one is never required symbolically; only
; the doors of a body holding a goal region or a goal item are pullable (the problem says).
(define (domain kitchens)
  (:requirements :strips :typing :negative-preconditions :existential-preconditions
                 :disjunctive-preconditions :conditional-effects)
  (:types movable region door - object
          surface space - region)
  (:predicates
    (handempty)
    (holding ?o - movable)
    (at ?o - movable ?r - region)
    (left ?o - movable ?r - region)
    (pullable ?d - door)
    (pulled ?d - door)
    (goal-first ?o - movable ?r - region)
    (goal-after ?o - movable ?r - region ?po - movable ?pr - region)
    (goal-at ?o - movable ?r - region)
    (achieved ?o - movable ?r - region)
    (covers ?l - movable ?r - region)
    (covered ?r - region)
    (crowded ?r - region)
    (fronted ?r - region)
    (open-top ?r - region)
    (top-only ?o - movable)
    (in-open ?o - movable))

  (:action pick
    :parameters (?o - movable ?r - region)
    :precondition (and (or (exists (?go - movable ?gr - region) (and (goal-first ?go ?gr) (not (achieved ?go ?gr))))
                           (exists (?go - movable ?gr - region ?po - movable ?pr - region)
                                   (and (goal-after ?go ?gr ?po ?pr) (achieved ?po ?pr) (not (achieved ?go ?gr)))))
                       (handempty)
                       (or (and (at ?o ?r) (not (covered ?r))) (covers ?o ?r)))
    :effect (and (holding ?o) (left ?o ?r) (not (handempty)) (not (at ?o ?r)) (not (achieved ?o ?r))
                 (not (covers ?o ?r)) (not (covered ?r))
                 (when (at ?o ?r) (not (crowded ?r)))
                 (when (and (at ?o ?r) (open-top ?r)) (in-open ?o))))

  (:action place
    :parameters (?o - movable ?r - region)
    :precondition (and (or (exists (?go - movable ?gr - region) (and (goal-first ?go ?gr) (not (achieved ?go ?gr))))
                           (exists (?go - movable ?gr - region ?po - movable ?pr - region)
                                   (and (goal-after ?go ?gr ?po ?pr) (achieved ?po ?pr) (not (achieved ?go ?gr)))))
                       (holding ?o) (not (left ?o ?r)) (not (crowded ?r))
                       (or (not (fronted ?r)) (and (fronted ?r) (not (top-only ?o)) (not (in-open ?o)))))
    :effect (and (at ?o ?r) (handempty) (not (holding ?o)) (not (in-open ?o))
                 (when (goal-at ?o ?r) (achieved ?o ?r))))

  (:action pull
    :parameters (?d - door)
    :precondition (and (or (exists (?go - movable ?gr - region) (and (goal-first ?go ?gr) (not (achieved ?go ?gr))))
                           (exists (?go - movable ?gr - region ?po - movable ?pr - region)
                                   (and (goal-after ?go ?gr ?po ?pr) (achieved ?po ?pr) (not (achieved ?go ?gr)))))
                       (handempty) (pullable ?d) (not (pulled ?d)))
    :effect (pulled ?d)))
