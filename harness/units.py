"""Unit conversions the harness's inputs need (the FMUs take SI; the paper's speeds are
in km/h, and RoadProfile's ``speed`` parameter is too)."""


def kmh_to_ms(speed):
    """A speed in km/h as m/s."""
    return speed / 3.6
