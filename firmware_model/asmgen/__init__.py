"""C3x assembly generated from a traced c3x tape (docs/asmgen.md).

``generate(kernel)`` turns a :class:`dsp.trace.interp.CompiledKernel` traced for c3x into
TI-syntax source for ``firmware_model.asm``; :class:`IssKernel` assembles it, runs it on the
instruction-set simulator one sample at a time and reads back the same outputs and state as
the tape interpreter, bit for bit.
"""

from .generate import AsmKernel, GenerateError, generate
from .runner import IssKernel

__all__ = ["AsmKernel", "GenerateError", "IssKernel", "generate"]
