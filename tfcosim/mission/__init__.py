"""The terrain-following mission: its configuration from the command line,
the named scenarios, the run pipeline (resolve, build, engine, sink,
evaluate, plots), the result sink with its contact and goal monitors, the
evaluation (true altitude, settled metrics) and the output folder."""
