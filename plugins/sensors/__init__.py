"""Layer I sensor plugins: SICK LMS serial driver, simulated laser, log replay."""
