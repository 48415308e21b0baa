"""``python -m regen_bench.bench <name> [args]``: run ``regen_bench.bench.<name>.main(args)``."""
from __future__ import annotations

import importlib
import logging
import pkgutil
import sys


def available() -> list[str]:
    """Names of the benchmark modules in this package."""
    import regen_bench.bench as pkg

    return sorted(m.name for m in pkgutil.iter_modules(pkg.__path__) if not m.name.startswith("_"))


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        sys.stderr.write(f"usage: python -m regen_bench.bench <name> [args]; names: {', '.join(available())}\n")
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if not name.isidentifier() or name not in available():
        sys.stderr.write(f"unknown benchmark {name!r}; expected one of: {', '.join(available())}\n")
        return 2
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    module = importlib.import_module(f"regen_bench.bench.{name}")
    rc = module.main(rest)
    return int(rc or 0)


if __name__ == "__main__":
    sys.exit(main())
