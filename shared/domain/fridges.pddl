; The symbolic domain of the Fridges problem sets: pick, place and pull.
;
; Deliberately optimistic: it does not know which door blocks what. Pulling a door is
; never required symbolically; geometry decides during refinement, and the learned
; scorer predicts it. Three modelling choices keep the top-k plans meaningful:
; - (left ?o ?r): an object is never put back into a region it was taken from (no loops);
; - (pulled ?d): each door is pulled at most once;
; - (in-open ?o): the item, as it stands, offers no grasp the hand carries through a front
;   (a wide item lying across the way the hand comes: `grasp_fit.py`): it goes into a
;   fronted space (every fridge's) only once set down elsewhere and taken again; the
;   disjunction's cases exclude each other, so K* finds each plan once;
; - every action needs some goal literal still unachieved, so no plan goes on after it:
;   the first goal, or a later one whose goal before it holds (`goal-first`,
;   `goal-after`). Exactly one such binding holds in any state of a one- or two-goal
;   problem, so K* finds each plan once, not once per open goal. The guard reads
;   (achieved ?o ?r), which place sets and pick clears, not (not (at ?o ?r)): an item's
;   `at` facts are one many-valued variable to the translator, and a negated value of it
;   becomes one operator per other value (ten times the operators in a kitchen).
(define (domain fridges)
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
    (fronted ?r - region)
    (in-open ?o - movable))

  (:action pick
    :parameters (?o - movable ?r - region)
    :precondition (and (or (exists (?go - movable ?gr - region) (and (goal-first ?go ?gr) (not (achieved ?go ?gr))))
                           (exists (?go - movable ?gr - region ?po - movable ?pr - region)
                                   (and (goal-after ?go ?gr ?po ?pr) (achieved ?po ?pr) (not (achieved ?go ?gr)))))
                       (handempty) (at ?o ?r))
    :effect (and (holding ?o) (left ?o ?r) (not (handempty)) (not (at ?o ?r)) (not (achieved ?o ?r))))

  (:action place
    :parameters (?o - movable ?r - region)
    :precondition (and (or (exists (?go - movable ?gr - region) (and (goal-first ?go ?gr) (not (achieved ?go ?gr))))
                           (exists (?go - movable ?gr - region ?po - movable ?pr - region)
                                   (and (goal-after ?go ?gr ?po ?pr) (achieved ?po ?pr) (not (achieved ?go ?gr)))))
                       (holding ?o) (not (left ?o ?r))
                       (or (not (fronted ?r)) (and (fronted ?r) (not (in-open ?o)))))
    :effect (and (at ?o ?r) (handempty) (not (holding ?o)) (not (in-open ?o))
                 (when (goal-at ?o ?r) (achieved ?o ?r))))

  (:action pull
    :parameters (?d - door)
    :precondition (and (or (exists (?go - movable ?gr - region) (and (goal-first ?go ?gr) (not (achieved ?go ?gr))))
                           (exists (?go - movable ?gr - region ?po - movable ?pr - region)
                                   (and (goal-after ?go ?gr ?po ?pr) (achieved ?po ?pr) (not (achieved ?go ?gr)))))
                       (handempty) (pullable ?d) (not (pulled ?d)))
    :effect (pulled ?d)))
