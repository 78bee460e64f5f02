"""The co-simulation core: the multirate schedule, the coupling algorithms
(Gauss-Seidel, Jacobi), the value exchange and wiring between FMUs, FMU
loading, the master that runs an SSP system, the C tick loop and batch
sessions, and `tfcosim simulate` for any SSP. It knows nothing of missions,
builds or studies: it runs FMUs."""
