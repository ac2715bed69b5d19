"""python -m benchmarks formats|kernels|sim|firmware|fast|baseline [--json] (host.cmd_bench)"""

import sys

from host.cmd_bench import main

sys.exit(main(sys.argv[1:]))
