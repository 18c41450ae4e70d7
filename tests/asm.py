"""The assembly of one compiled function, without the functions linked in beside it.

numba's ``inspect_asm`` lists every function of the dispatcher's module: the ones it calls
that were not inlined (the belly solver, the sinkage helpers) and the Python wrappers. A
test that looks for vector code in the whole listing would pass on a scalar loop whose
callee is vectorised; it must look at the function's own body.
"""

from __future__ import annotations

import re

# A function's label: a symbol at the start of a line (local labels start with a dot).
_LABEL = re.compile(r"(?m)^([A-Za-z_$][\w.$]*):")


def own_assembly(dispatcher, signature=None) -> str:
    """The body of the function of ``dispatcher`` itself (numba's mangled name holds the
    length-prefixed Python name; its CPython and cfunc wrappers are left out)."""
    asm = dispatcher.inspect_asm(signature or dispatcher.signatures[0])
    name = dispatcher.py_func.__name__
    tag = f"{len(name)}{name}"
    starts = [(m.start(), m.group(1)) for m in _LABEL.finditer(asm)]
    bodies = [asm[start:end] for (start, label), (end, _) in
              zip(starts, starts[1:] + [(len(asm), "")])
              if tag in label and not label.startswith(("_ZN7cpython", "cfunc"))]
    if not bodies:
        raise LookupError(f"no function labelled like {name} in its assembly")
    return "".join(bodies)
