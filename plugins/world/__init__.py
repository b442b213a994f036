"""Simulated world plugins ("fake plugins"): doors, elevators, charger, battery, people,
optical lines and the differential-drive base, registered through the hooks like real ones."""
