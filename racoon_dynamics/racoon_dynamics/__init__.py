"""Free-floating multibody simulation of servicer, arm and target (thesis §2.3.1, ch. 3).

The simulation core and the `dynamics` node arrive with issue 3; this package holds metadata only."""
