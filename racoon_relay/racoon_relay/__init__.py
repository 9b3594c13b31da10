"""TM/TC relay through a simulated GEO satellite (thesis §2.2.1).

The link model and the `relay` node arrive with issue 7; metadata only for now."""
