"""Physics facts that the mutation catalogue (mutation/catalogue.py) found unguarded:
each test states a hand value, an analytic limit, an energy balance or an independent
reference that one of the catalogue's bugs violates and no other test checked."""
