"""The build: the four FMUs (pythonfmu wrappers of the physics in
`components/`, as FMI 2.0 and FMI 3.0), their model descriptions and
documentation, the C launcher and the compiled physics, the SSP archive and
the per-user build cache that `tfcosim run` builds into."""
