"""python -m benchmarks SUITE [--json]: the suites of host.cmd_bench.SUITES (``rotorfdi bench --help``)."""

import sys

from host.cmd_bench import main

sys.exit(main(sys.argv[1:]))
