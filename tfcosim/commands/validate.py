"""``tfcosim validate``: fmpy's validation of the built FMUs."""
from __future__ import annotations

from pathlib import Path



def add_arguments(v) -> None:
    v.add_argument("fmus", nargs="*", help="FMU files (default: build/fmus/*.fmu, else the FMUs "
                                           "`tfcosim run` uses, from the per-user cache)")
    v.add_argument("--out", help="build folder whose fmus/ to validate (default: build)")


def main(args) -> int:
    from ..build.builder import validate_fmus
    fmus = [Path(p) for p in args.fmus] or sorted((Path(args.out or "build") / "fmus").glob("*.fmu"))
    if not fmus and args.out is None:   # no ./build: the build `tfcosim run` uses (per-user cache)
        from ..build.cache import default_ssp_path, ensure_built
        ssp = ensure_built(default_ssp_path(), quiet=False)
        fmus = sorted((ssp.parent / "fmus").glob("*.fmu"))
    if not fmus:
        raise FileNotFoundError(f"no FMUs in {Path(args.out or 'build') / 'fmus'}; run `tfcosim build` first")
    problems = validate_fmus(fmus)
    n = 0
    for name, errs in problems.items():
        print(f"{name}: {'OK' if not errs else f'{len(errs)} problem(s)'}")
        for e in errs:
            print(f"  - {e}")
        n += len(errs)
    return min(n, 100)
