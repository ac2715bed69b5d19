"""python -m benchmarks formats|kernels|sim [--json]"""

import sys

from host.cmd_bench import main

sys.exit(main(sys.argv[1:]))
