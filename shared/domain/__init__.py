"""The symbolic domain: PDDL, grounded operators, and the literals the learner reads."""
