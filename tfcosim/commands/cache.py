"""``tfcosim cache list|prune``: the per-user build cache's entries (builds,
unpacked FMUs, compiled tick loops, key records) with their size and last
use, and removing the least recently used down to a size bound
(:mod:`tfcosim.build.prune`)."""
from __future__ import annotations

import time

DESCRIPTION = ("The per-user build cache ($TFCOSIM_CACHE, else $XDG_CACHE_HOME/tfcosim, else ~/.cache/tfcosim): "
               "'list' shows every entry with its size and last use; 'prune' removes the least recently used "
               "until the cache holds at most --max-size (never the build the current sources use, nor an "
               "entry used in the last seconds). A new build prunes to $TFCOSIM_CACHE_MAX_SIZE (default 2G).")


def add_arguments(c) -> None:
    c.add_argument("action", choices=("list", "prune"), help="list the entries, or prune them")
    c.add_argument("--max-size", default="2G", metavar="SIZE",
                   help="prune: the bound (bytes, or with K, M, G: binary units), default 2G")
    c.add_argument("--dry-run", action="store_true", help="prune: say what would be removed, remove nothing")


def _ago(t: float, now: float) -> str:
    s = max(0.0, now - t)
    for unit, n in (("d", 86400), ("h", 3600), ("min", 60)):
        if s >= n:
            return f"{s / n:.0f} {unit} ago"
    return f"{s:.0f} s ago"


def main(args) -> int:
    from ..build.prune import entries, format_size, parse_size, prune
    from ..util.cache import cache_dir
    now = time.time()
    root = cache_dir()
    if args.action == "list":
        ents = entries(root)
        print(f"{'kind':<10} {'entry':<52} {'size':>10}  last use")
        for e in ents:
            mark = "  (in use)" if e.in_use else ""
            print(f"{e.kind:<10} {e.name:<52} {format_size(e.size):>10}  "
                  f"{time.strftime('%Y-%m-%d %H:%M', time.localtime(e.last_use))} ({_ago(e.last_use, now)}){mark}")
        print(f"{format_size(sum(e.size for e in ents))} in {len(ents)} entries in {root}")
        return 0
    bound = parse_size(args.max_size)
    removed, kept = prune(bound, root, dry_run=args.dry_run, now=now)
    verb = "would remove" if args.dry_run else "removed"
    for e in removed:
        print(f"{verb} {e.name} ({format_size(e.size)}, used {_ago(e.last_use, now)})")
    left = sum(e.size for e in kept)
    print(f"{verb} {len(removed)} entries, {format_size(sum(e.size for e in removed))}; "
          f"{format_size(left)} in {len(kept)} entries left in {root} (bound {format_size(bound)})")
    return 0
