"""The simulation: a day of a robot fleet in a building, faster than real time.

- :mod:`~executive.simulation.scenario`: scenario files (building, robots, jobs, faults);
- :mod:`~executive.simulation.world`: the simulated world and the device bus;
- :mod:`~executive.simulation.faults`: fault injection and accounting;
- :mod:`~executive.simulation.agents`: one executive per robot, tasks and events;
- :mod:`~executive.simulation.run`: the mission server and the simulation loop;
- :mod:`~executive.simulation.report`: report.json, events.jsonl, plots.
"""
