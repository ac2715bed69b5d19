"""python -m benchmarks SUITE [--json]: the suites of host.cli.cmd_bench.SUITES
(``rotorfdi bench --help``)."""

import sys

from host.cli.cmd_bench import main

sys.exit(main(sys.argv[1:]))
