"""Errors raised while generating problems."""


class UnknownProblemSet(ValueError):
    pass


class SamplingFailed(RuntimeError):
    """Bounded rejection sampling ran out; the message says what to change."""
