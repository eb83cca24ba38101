"""Common library of the PIGI system: schemas, the symbolic domain, world building.

Nothing in here imports a service.
"""
