"""``recover``: rewrite a bag cut short by a crash (or damaged) into a complete, indexed bag."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from iwm_bag.recovery import recover
from iwm_core.cli.common import CommandParser, jsonable, run_command

__all__ = ["main"]


def _main(argv: list[str] | None) -> int:
    p = CommandParser(prog="recover", description=__doc__.splitlines()[0])
    p.add_argument("bag", type=Path, help="a bag folder or .mcap file (left untouched)")
    p.add_argument("-o", "--output", type=Path, default=None, metavar="DIR",
                   help="the new bag folder (default: <name>_recovered beside the bag; never overwritten)")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    r = recover(args.bag, args.output)
    total = sum(r.messages.values())
    if args.json:
        print(json.dumps(jsonable({"source": str(r.source), "output": str(r.output), "messages": r.messages,
                                   "seconds": r.seconds, "damage": r.damage, "skipped_topics": r.skipped_topics}),
                         indent=2))
        return 0
    state = (f"the file ends or is damaged at: {r.damage}; everything before it was kept" if r.damage
             else "the file was whole")
    print(f"recover: {r.output}: kept {total} messages over {r.seconds:.3f} s of recording ({state})")
    for topic, n in sorted(r.messages.items()):
        print(f"  {topic:<32}{n:>10}")
    if r.skipped_topics:
        print(f"  left out (type unknown here): {', '.join(r.skipped_topics)}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """``recover BAG [-o DIR]``: a bag cut short by a crash, or damaged, rewritten complete and indexed.

    Parameters
    ----------
    argv : list of str, optional
        The command's arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status (0 done, 2 bad input, others as ``--help`` says).
    """
    return run_command("recover", lambda: _main(argv))


if __name__ == "__main__":
    sys.exit(main())
