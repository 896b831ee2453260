"""Running a plan on arms that keep their own clocks: its temporal plan graph
(`graph`) and a simulator of perturbed executions (`simulate`)."""
