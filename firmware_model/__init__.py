"""The TMS320C32 target: cycle accounting, memory map, peripherals, table ABI and the firmware
program.

``firmware_model.run(chunks, tables, config=...)`` streams a recording (consecutive chunks)
through the firmware and yields a diagnosis record per window; ``Target`` is the card itself.
Those load on first use (the firmware pulls in numpy kernels, scipy and numba), so importing a
light submodule (``firmware_model.memmap``) or ``ENGINES`` costs nothing.
"""

__all__ = ["ENGINES", "Target", "TargetConfig", "run"]

from firmware_model.engines import ENGINES

_FROM_TARGET = ("Target", "TargetConfig", "run")


def __getattr__(name: str):
    if name in _FROM_TARGET:
        from firmware_model import target
        return getattr(target, name)
    raise AttributeError(f"module 'firmware_model' has no attribute {name!r}")
