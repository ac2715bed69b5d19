"""The trace compiler: a kernel step run once on symbolic values (``tracer``) gives a tape per
number format; the tape runs in the numba interpreter (``interp``) or as straight-line code
generated from it (``codegen``), both calling the one set of per-operation rules in
``semantics``; ``compiled_chain`` runs the keyphasor and SVF + RLS chain kernels that way.

It sits above the kernels it traces: a kernel imports ``dsp.formats``, never this package.
"""
