"""Value references: the declaration order of a slave's parameters and variables,
append-only, so that a variable added in a later release never moves an earlier one.

Both the slave (``slave.PhysicsSlave.declarations``, which registers the variables with
pythonfmu in this order) and the model-description generator (``harness.model_description``)
number the variables from here; this module imports nothing, so the generator can read
tables without loading pythonfmu.
"""


def declaration_order(table, variables):
    """Parameters and variables in value-reference order: by release, and within a
    release the table first, then the variables, each in declaration order. New
    entries carry a later release, so existing value references never move."""
    entries = [(getattr(p, "release", 0), 0, k, p) for k, p in enumerate(table)]
    entries += [(getattr(v, "release", 0), 1, k, v) for k, v in enumerate(variables)]
    return [e[3] for e in sorted(entries, key=lambda e: e[:3])]
