"""Inert stand-in for CasADi, used only where the real package cannot be installed.

crazyflow imports CasADi at import time to build its *symbolic* models (for MPC/Acados users); its
numeric simulation never calls it. The real wheel (~93 MB) is larger than what can be carried to
the GPU machine, so `benchmarks/physics_throughput.py` puts this folder on sys.path only when
`import casadi` fails, and says so in its output. Every name resolves to one inert symbol that
absorbs calls, attribute access, indexing and arithmetic, so that crazyflow's module-level symbol
definitions run; any attempt to evaluate a symbolic expression would give meaningless results.
"""


class _Inert:
    """A symbol that absorbs every operation and returns itself."""

    def __getattr__(self, name):
        return self

    def __call__(self, *args, **kwargs):
        return self

    def __getitem__(self, key):
        return self

    def __setitem__(self, key, value):
        pass

    def __iter__(self):
        return iter(())

    def __bool__(self):
        return False

    def __repr__(self):
        return "<casadi stub symbol>"


def _absorb(self, *args, **kwargs):
    return self


for _name in ("add", "radd", "sub", "rsub", "mul", "rmul", "truediv", "rtruediv", "matmul",
              "rmatmul", "pow", "rpow", "neg", "pos", "abs", "lt", "le", "gt", "ge", "eq", "ne",
              "mod", "floordiv", "and", "or"):
    setattr(_Inert, f"__{_name}__", _absorb)
_Inert.__hash__ = object.__hash__

_SYMBOL = _Inert()
IS_STUB = True


def __getattr__(name):
    return _SYMBOL
