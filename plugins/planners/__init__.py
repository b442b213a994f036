"""Layer IV planner plugins: job schedulers, route planners, local planner."""
