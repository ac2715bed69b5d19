"""How the target executes the firmware (``TargetConfig.engine``, firmware_model.target).

A module of its own, so the command line lists the engines without loading the firmware.
"""

ENGINES = ("auto", "codegen", "interp", "counting", "iss")
