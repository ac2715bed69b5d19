"""The TMS320C32 target: cycle accounting, memory map, peripherals, table ABI and the firmware program.

``firmware_model.run(chunks, tables, config=...)`` streams a recording (consecutive chunks)
through the firmware and yields a diagnosis record per window; ``Target`` is the card itself.
"""

from firmware_model.target import Target, TargetConfig, run

__all__ = ["Target", "TargetConfig", "run"]
