"""``python -m game.bench {load,reopen,update,crowd,render} ...``: every benchmark, one entry."""
import sys

from game.bench import reopen, runner


def main(argv: list[str]) -> int:
    if argv[:1] == ["reopen"]:
        return reopen.main(argv[1:])
    return runner.main(argv)


sys.exit(main(sys.argv[1:]))
