; The symbolic domain of the Fridges problem sets: pick, place and pull.
;
; Deliberately optimistic: it does not know which door blocks what. Pulling a door is
; never required symbolically; geometry decides during refinement, and the learned
; scorer predicts it. Three modelling choices keep the top-k plans meaningful:
; - (left ?o ?r): an object is never put back into a region it was taken from (no loops);
; - (pulled ?d): each door is pulled at most once;
; - every action needs some goal literal still unachieved, so no plan goes on after it.
(define (domain fridges)
  (:requirements :strips :typing :negative-preconditions :existential-preconditions)
  (:types movable region door - object
          surface space - region)
  (:predicates
    (handempty)
    (holding ?o - movable)
    (at ?o - movable ?r - region)
    (left ?o - movable ?r - region)
    (pullable ?d - door)
    (pulled ?d - door)
    (goal-at ?o - movable ?r - region))

  (:action pick
    :parameters (?o - movable ?r - region)
    :precondition (and (exists (?go - movable ?gr - region) (and (goal-at ?go ?gr) (not (at ?go ?gr))))
                       (handempty) (at ?o ?r))
    :effect (and (holding ?o) (left ?o ?r) (not (handempty)) (not (at ?o ?r))))

  (:action place
    :parameters (?o - movable ?r - region)
    :precondition (and (exists (?go - movable ?gr - region) (and (goal-at ?go ?gr) (not (at ?go ?gr))))
                       (holding ?o) (not (left ?o ?r)))
    :effect (and (at ?o ?r) (handempty) (not (holding ?o))))

  (:action pull
    :parameters (?d - door)
    :precondition (and (exists (?go - movable ?gr - region) (and (goal-at ?go ?gr) (not (at ?go ?gr))))
                       (handempty) (pullable ?d) (not (pulled ?d)))
    :effect (pulled ?d)))
