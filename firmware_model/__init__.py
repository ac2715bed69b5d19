"""The TMS320C32 target: cycle accounting, memory map, peripherals, table ABI and the firmware program."""
