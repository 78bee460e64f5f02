"""Small helpers shared by every layer: atomic file writing and run folders,
the results CSV writer, the per-user cache folder and its unpacked-FMU cache,
the system C compiler, lazy package attributes. They import nothing else of
tfcosim."""
