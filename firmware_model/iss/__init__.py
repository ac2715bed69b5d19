"""Instruction-set simulator of the TMS320C32 (docs/iss.md): the firmware's assembly, run.

``Machine().load(image)`` then ``run(n)``; registers by name, memory by address.  Words are
decoded once into an int64 table (decode.py, layout.py) and executed by one compiled loop
(core.py) whose floating point is ``dsp.formats.c3x``'s.  Instructions and cycles are counted:
the cycle model (pipeline.py, cache.py) is a scoreboard over the register groups, the on-chip
RAM blocks, the external bus with the map's wait states and the 64-word cache.  Interrupts
(interrupts.py: IE/IF/GIE, the 'C32 vector table, IDLE) and devices (devices.py: timers 0 and
1, the ADC and the host link on IOSTRB, the photo switch on INT0) are looked at through one
next-event compare a word.
"""

from .decode import DecodeError, decode_program, decode_word
from .machine import Machine, RunResult, SimulationError

__all__ = ["DecodeError", "Machine", "RunResult", "SimulationError", "decode_program",
           "decode_word"]
