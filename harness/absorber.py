"""What SpEhsa's parameter table implies at the stroke, computed by the physics' own
functions (``fmu_src.sp_ehsa.drivetrain``), for the harness's paper columns and prose.
"""

from fmu_src.sp_ehsa import drivetrain


def driven_gain(p):
    """B [N at the stroke per N.m at the generator]: the torque gain of the train with
    power flowing into it (the generator driven), in ``p``'s efficiency model."""
    return drivetrain.torque_gain(p, drivetrain.stage_factors(p, True, int(p["efficiency_model"])))


def friction_force(p):
    """Coulomb friction seen at the stroke [N]: T_cu B."""
    return p["T_cu"] * driven_gain(p)
