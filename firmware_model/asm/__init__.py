"""TMS320C3x assembler and disassembler for the firmware's instruction set (docs/assembler.md).

``assemble(source, bases)`` gives a :class:`Program` (words per section, symbols, listing);
``disassemble(word, address)`` gives text that assembles back to the same word.
"""

from .assembler import ListingLine, Program, assemble, assemble_file, assemble_statement
from .disassembler import disassemble
from .errors import AsmError

__all__ = ["AsmError", "ListingLine", "Program", "assemble", "assemble_file",
           "assemble_statement", "disassemble"]
