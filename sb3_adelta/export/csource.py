"""C text shared by the numeric builds of :mod:`sb3_adelta.export`: what is exported (:class:`ExportSpec`),
C initialisers, and the controller of Fig. 4.4 on the integer path (thesis §4.3).

Nothing a user supplies reaches the C text but numbers formatted by the initialisers here and the
checked prefix: comments are fixed text (a skew's spec, an env id or a repr never goes in)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sb3_adelta.linear.basis import Basis, BicycleBasis, PolynomialBasis
from sb3_adelta.linear.qfunctions import DecoupledLinearQ

__all__ = ["FLOAT32_MAX", "FLOAT32_TINY", "MAX_NAME_LENGTH", "MAX_SKEW_TABLE", "STANDARD_HEADERS", "ExportSpec",
           "ExportedC", "C_INT_RANGES", "bound_weights", "c_doubles", "c_floats", "c_ints", "check_controller",
           "check_name", "check_weights", "controller_core", "controller_operations", "decision_rows", "decode_c",
           "factor_table_c", "head_weights", "level_type", "polynomial_sources", "reset_c", "run_length_c",
           "skewed_actions", "state_struct", "weight_differences"]

MAX_SKEW_TABLE = 4096  # a skewed grid is exported as a table of A per level: at most this many levels
# C99 keeps 31 significant characters of an external name: NAME_action and NAME_decide stay within them
MAX_NAME_LENGTH = 24
# NAME.h beside the code is found first by `#include <...>` under -I<out>, so a file named after a header
# of the C library (C11, POSIX, or one that glibc's and gcc's own headers include) would hide that header
STANDARD_HEADERS = frozenset(
    "assert complex ctype errno fenv float inttypes iso646 limits locale math setjmp signal stdalign stdarg "
    "stdatomic stdbit stdbool stdckdint stddef stdint stdio stdlib stdnoreturn string tgmath threads time uchar "
    "wchar wctype aio cpio dirent dlfcn fcntl fmtmsg fnmatch ftw glob grp iconv langinfo libgen monetary mqueue "
    "ndbm netdb poll pthread pwd regex sched search semaphore spawn strings stropts syslog tar termios trace "
    "ulimit unistd utime utmp utmpx wordexp features alloca endian malloc memory syslimits newlib".split())
FLOAT32_MAX = float(np.finfo(np.float32).max)
FLOAT32_TINY = float(np.finfo(np.float32).tiny)  # the smallest normal float32
_IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


def check_name(name: object) -> str:
    """``name``, if it can prefix every exported symbol and name the files: a C identifier of at most
    :data:`MAX_NAME_LENGTH` characters that starts with a letter and has no ``__`` (the include guard
    ``NAME_H`` and the symbols ``NAME_...`` are then not reserved for the implementation), and is not
    the name of a standard header (:data:`STANDARD_HEADERS`, in any case)."""
    if not isinstance(name, str) or not _IDENTIFIER.fullmatch(name) or len(name) > MAX_NAME_LENGTH:
        raise ValueError(f"name must be a C identifier of at most {MAX_NAME_LENGTH} characters (letters, digits "
                         f"and _, starting with a letter), got {name!r}")
    if "__" in f"{name}_":
        raise ValueError(f"name must not contain '__' or end in '_' (the C symbols NAME_... and the include "
                         f"guard NAME_H would be reserved identifiers), got {name!r}")
    if name.lower() in STANDARD_HEADERS:
        raise ValueError(f"name {name!r} would write {name}.h, which hides the C library's <{name.lower()}.h> "
                         "when the folder is on the include path; choose another name")
    return name


@dataclass
class ExportSpec:
    """What one export writes: the C prefix, the plant's observation size, the front end and the policy
    (``weights``/``bias``: the joint Q's, (n_actions, k) and (n_actions,); ``heads``: a decoupled Q's
    w_{j,1} − w_{j,0} per head, (n_heads, k), or None for a joint Q)."""

    name: str
    plant_dim: int
    front: Any
    basis: Basis
    weights: NDArray[np.float64]
    bias: NDArray[np.float64]
    heads: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        check_name(self.name)  # every C symbol is built on it


@dataclass(frozen=True)
class ExportedC:
    """The written files and what a caller must size: ``obs_dim`` observation entries in, ``n_vars`` actions
    out (float, or int32 in Q formats in the fixed-point build: :attr:`interface`)."""

    header: Path
    source: Path
    name: str
    obs_dim: int
    n_vars: int
    n_actions: int
    level_bits: int  # the width of the state's level entries: 32, or 64 for resolutions near 2^31 and beyond
    # (the float path keeps a double level and Δ instead: see ``integer_path``)
    operations: dict[str, dict[str, int]]  # per part of a step (features, decision, controller): ops by kind
    numeric: str = "float32"
    formats: Any = None  # the fixed-point build's Q formats (:class:`sb3_adelta.export.fixedpoint.FixedFormats`)
    integer_path: bool = True  # False: the float path (factors that are not powers of two), float32 build only
    n_levels: int = 256  # R, the controller's resolution
    verification: Any = None  # with export_c(verify=True): its :class:`sb3_adelta.export.verify.Verification`

    @property
    def interface(self) -> str:
        """What the C step takes and gives, in the header's terms (one line, as ``sb3-adelta export`` prints it)."""
        if self.numeric == "fixed":
            prefix = self.name.upper()
            takes, gives = (f"int32, Q formats {prefix}_OBS_FRAC", f"int32, Q formats {prefix}_ACTION_FRAC")
        else:
            takes, gives = "float", "float, physical units"
        return (f"{self.obs_dim} observation entries in ({takes}), {self.n_vars} action(s) out ({gives}), "
                f"{self.n_actions} decisions")


def c_floats(values: Any, what: str, normal: bool = False) -> str:
    """A C initialiser of floats, each the float32 nearest to the value (repr of float32 round-trips).

    A value that float32 cannot hold (non-finite, or beyond ±FLT_MAX, which would round to ``inff``) is
    refused, naming ``what``; with ``normal``, so is a non-zero value below float32's normal range (a
    scale that is divided by, which would flush to zero or lose its bits)."""
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    with np.errstate(over="ignore"):
        single = v.astype(np.float32)
    bad = ~np.isfinite(single)
    if normal:
        bad |= (v != 0) & (np.abs(v) < FLOAT32_TINY)
    if bad.any():
        raise ValueError(f"{what} holds {float(v[bad][0])!r}, which float32 cannot hold: the float32 build needs "
                         f"values within ±{FLOAT32_MAX:.8g}" + (f" and, if not 0, at least {FLOAT32_TINY:.8g} in "
                                                                "magnitude" if normal else ""))
    return ", ".join(f"{float(x)!r}f" for x in single)


def c_doubles(values: Any, what: str) -> str:
    """A C initialiser of doubles (repr round-trips); a value that is not finite is refused, naming ``what``."""
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{what} must be finite to be exported, got {float(v[~np.isfinite(v)][0])!r}")
    return ", ".join(f"{float(x)!r}" for x in v)


C_INT_RANGES = {"int16_t": (-(2**15), 2**15 - 1), "int32_t": (-(2**31), 2**31 - 1), "int64_t": (-(2**63), 2**63 - 1)}


def c_ints(values: Any, ctype: str, what: str) -> str:
    """A C initialiser of integers of type ``ctype`` (a key of :data:`C_INT_RANGES`): a value that is not
    an integer or that the type cannot hold is refused, naming ``what`` and the type's range."""
    low, high = C_INT_RANGES[ctype]
    out = []
    for v in np.asarray(values, dtype=object).reshape(-1):  # Python ints: exact at any size
        if isinstance(v, (float, np.floating)) and not float(v).is_integer():
            raise ValueError(f"{what} must be integers to be exported, got {v!r}")
        if not low <= int(v) <= high:
            raise ValueError(f"{what} holds {int(v)}, beyond {ctype}'s range [{low}, {high}] in the exported C")
        out.append(str(int(v)))
    return ", ".join(out)


def check_weights(s: ExportSpec) -> None:
    """The weight differences w_a − w_0 and b_a − b_0 that both builds hold (a decoupled Q: each head's
    w_{j,1} − w_{j,0}): finite, and the largest of them within float32's normal range (below it float32
    keeps too few bits of any of them; the fixed-point formats are chosen from the same largest value)."""
    w, b = decision_rows(s)
    values = np.abs(np.concatenate([w.reshape(-1), b.reshape(-1)]))
    if not np.all(np.isfinite(values)):
        raise ValueError("the model's weight differences w_a - w_0 overflow float64; weights that large cannot be "
                         "exported")
    largest = float(values.max(initial=0.0))
    if largest > 0 and not FLOAT32_TINY <= largest <= FLOAT32_MAX:
        raise ValueError(f"the largest of the model's weight differences w_a - w_0 (WEIGHT, BIAS) is {largest:.3g}; "
                         f"the export needs it within float32's range [{FLOAT32_TINY:.3g}, {FLOAT32_MAX:.3g}] (or "
                         "all of them zero)")


def _reach(controller: Any) -> int:
    """The largest |level ± step| the integer path computes: (R − 1) + max(magnitudes) · Δmax, exactly."""
    return (int(controller.resolution) - 1) + int(max(controller.magnitudes)) * int(controller.delta_max)


def check_controller(s: ExportSpec) -> None:
    """What the exported controller's integer types need: on the integer path, the level ± the largest
    step, (R − 1) + max(magnitudes) · Δmax, within int64 (the state's level, the step and its product
    with a magnitude are int64 when they pass int32); the run count within int32 (it saturates at
    ``run_length``); the decision index within int32."""
    c = s.front.controller
    if c.integer_path and _reach(c) > 2**63 - 1:
        raise ValueError(f"the export's integer path computes level +- magnitude * delta in int64: (resolution - 1) "
                         f"+ max(magnitudes) * delta_max must be at most 2**63 - 1, got {_reach(c)} (resolution "
                         f"{c.resolution}, magnitudes {list(c.magnitudes)}, delta_max {c.delta_max})")
    if c.run_length > 2**31 - 1:
        raise ValueError(f"the export counts equal decisions in int32: run_length must be at most 2**31 - 1, got "
                         f"{c.run_length}")
    if int(s.front.action_space.n) > 2**31 - 1:
        raise ValueError(f"the export's decision index is an int32: the env's {int(s.front.action_space.n)} "
                         "decisions must be at most 2**31 - 1")


def level_type(s: ExportSpec) -> str:
    """int32_t unless a level plus the largest step can leave it (resolutions near 2^31 and beyond, or
    large Δmax · magnitude); the step and its product with a magnitude use the same type."""
    return "int32_t" if _reach(s.front.controller) < 2**31 else "int64_t"


def run_length_c(s: ExportSpec) -> tuple[str, str]:
    """(the exponent m of K in e_n and the state, the statement that counts the run), shared by the
    integer and float paths: Fig. 4.4's e_n × e_(n−1) without a multiplication (§4.3; 0 after a reset,
    else ±1), or CVSD's +1 once ``run_length`` equal decisions are in a row. The count stops at
    ``run_length``, all the rule asks of it, so it never overflows however long a run lasts."""
    c = s.front.controller
    if c.run_length == 2:
        return "s->e_prev[j] == 0 ? 0 : (e == s->e_prev[j] ? 1 : -1)", ""
    length = c_ints([c.run_length], "int32_t", "run_length")
    return (f"s->e_prev[j] == 0 ? 0 : (s->run[j] >= {length} ? 1 : -1)",
            f"    s->run[j] = e != s->e_prev[j] ? 1 : (s->run[j] < {length} ? s->run[j] + 1 : {length});\n")


def weight_differences(weights: NDArray, bias: NDArray) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Q_a − Q_0's weights and bias, in float64."""
    w, b = np.asarray(weights, dtype=np.float64), np.asarray(bias, dtype=np.float64)
    return w - w[0], b - b[0]


def head_weights(model: Any) -> NDArray[np.float64] | None:
    """Each head's w_{j,1} − w_{j,0} of a decoupled linear Q (:class:`~sb3_adelta.linear.qfunctions.DecoupledLinearQ`,
    the model's or the policy's), shape (n_heads, k); None for any other model."""
    q = getattr(getattr(model, "policy", model), "q", None)
    if not isinstance(q, DecoupledLinearQ):
        return None
    W = q.head_weights
    return W[:, 1] - W[:, 0]


def decision_rows(s: ExportSpec) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The rows the C decision holds, in float64: the joint Q's w_a − w_0 and b_a − b_0 for a >= 1 (the
    greedy action is the largest of 0 and these), or a decoupled Q's w_{j,1} − w_{j,0} per head with no
    bias (head j's choice is 1 where its row's value is > 0)."""
    if s.heads is not None:
        return np.asarray(s.heads, dtype=np.float64), np.zeros(len(s.heads))
    w, b = weight_differences(s.weights, s.bias)
    return w[1:], b[1:]


def bound_weights(heads: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Weights and bias whose differences from row 0 are the heads' rows: what the builds' Q bounds
    (:func:`~sb3_adelta.export.float32.float32_q_bound`, :func:`~sb3_adelta.export.fixedpoint.fixed_q_bound`)
    take to bound the error of every head's Q_j(s, 1) − Q_j(s, 0)."""
    return np.vstack([np.zeros(heads.shape[1]), heads]), np.zeros(len(heads) + 1)


def polynomial_sources(b: PolynomialBasis) -> list[int]:
    """Per variable of the polynomial, the observation entry it reads (-1: zero); the bicycle's ψ̄ (variable
    5) reads ψ's entry, from which the C code derives it."""
    if isinstance(b, BicycleBasis):
        return [-1 if v is None else v for v in b.variable_sources]
    return list(range(b.exponents.shape[1]))


def factor_table_c(b: PolynomialBasis) -> str:
    """``#define WIDTH`` and ``FACTOR[term][slot] = {variable, power}`` (power 0: an unused slot), the
    terms the C code multiplies out."""
    width = max(1, int((b.exponents > 0).sum(axis=1).max()))
    factors = np.zeros((b.n_features, width, 2), dtype=np.int64)
    for t, term in enumerate(b.exponents):
        used = [(j, int(p)) for j, p in enumerate(term) if p > 0]
        if used:  # the constant term has none
            factors[t, : len(used)] = used
    what = "the polynomial's exponents and variable indices (FACTOR)"
    rows = ", ".join("{" + ", ".join("{" + c_ints(pair, "int16_t", what) + "}" for pair in row) + "}"
                     for row in factors)
    return f"#define WIDTH {width}\nstatic const int16_t FACTOR[{b.n_features}][WIDTH][2] = {{{rows}}};"


def skewed_actions(controller: Any) -> NDArray[np.float64]:
    """A of every level of a skewed grid, (n_vars, R): the controller's own A of each level
    (:meth:`~sb3_adelta.control.controller.AdaptiveDelta.action_at`), so the table is what a step gives."""
    levels = np.repeat(np.arange(controller.resolution)[:, None], controller.n_vars, axis=1)
    return controller.action_at(levels).T


def controller_operations(s: ExportSpec) -> int:
    """Integer operations of :func:`controller_core` per step: per variable that decides, the exponent
    (2 compares), Δ's exponent and its clip (1 add, 2 compares; none with constant Δ), the step (a
    shift, and one more for magnitudes), A's level and its clip (1 compare, 1 add, 2 compares)."""
    f = s.front
    deciding = 1 if f.decisions == "one-at-a-time" else f.n_vars
    return deciding * (9 + (0 if f.n_magnitudes == 1 else 1) - (3 if f.controller.mode == "constant" else 0))


def state_struct(s: ExportSpec) -> str:
    """The C struct of the controller's state: the integer path's level and Δ exponent, or the float
    path's level (counted from the grid's centre) and Δ, as :class:`~sb3_adelta.control.controller.AdaptiveDelta`
    keeps them."""
    n, c = s.front.n_vars, s.front.controller
    if c.integer_path:
        first = (f"    {level_type(s)} level[{n}];   /* A as a grid level in [0, R - 1] */\n"
                 f"    int32_t shift[{n}];   /* Delta = 2^shift levels */")
    else:
        first = (f"    double level[{n}];   /* A's level counted from the grid's centre, (R - 1) / 2 */\n"
                 f"    double delta[{n}];   /* Delta in levels */")
    return f"""typedef struct {{
{first}
    int32_t e_prev[{n}];  /* the last decision, -1 or +1 (0 after a reset) */
    int32_t run[{n}];     /* equal decisions in a row, counted up to the run length (its rule) */
}} {s.name}_state;"""


def reset_c(s: ExportSpec, step_state: str, initial: str) -> str:
    """``NAME_reset``: every variable's level to LEVEL0, its Δ state (``shift`` or ``delta``) to
    ``initial``, e_prev and the run count to 0."""
    return f"""void {s.name}_reset({s.name}_state *s) {{
    int32_t j;
    for (j = 0; j < {s.front.n_vars}; ++j) {{
        s->level[j] = LEVEL0[j];
        s->{step_state}[j] = {initial};
        s->e_prev[j] = 0;
        s->run[j] = 0;
    }}
}}
"""


def decode_c(s: ExportSpec) -> str:
    """The body of ``apply``: a decision index to each deciding variable's direction and magnitude."""
    f, n = s.front, s.front.n_vars
    base = 2 * f.n_magnitudes
    if f.decisions == "one-at-a-time":
        return (f"    int32_t j = a / {base}, digit = a % {base};\n"
                f"    control(s, j, (digit & 1) ? 1 : -1, digit >> 1);\n")
    return (f"    int32_t j, rest = a;\n"
            f"    int32_t digit[{n}];\n"
            f"    for (j = {n} - 1; j >= 0; --j) {{ digit[j] = rest % {base}; rest /= {base}; }}\n"
            f"    for (j = 0; j < {n}; ++j) control(s, j, (digit[j] & 1) ? 1 : -1, digit[j] >> 1);\n")


def _magnitude_c(s: ExportSpec) -> tuple[str, str]:
    """(the statement that scales the step by its magnitude, the table it reads): none for (1,), a shift
    for powers of two, else a multiply."""
    c, M = s.front.controller, s.front.n_magnitudes
    shifts = [int(math.log2(m)) for m in c.magnitudes if float(math.log2(m)).is_integer()]
    if M == 1 and c.magnitudes[0] == 1:
        return "", ""
    if len(shifts) == M:
        return ("    step <<= MAGNITUDE_SHIFT[magnitude];\n",
                f"static const int32_t MAGNITUDE_SHIFT[{M}] = {{{c_ints(shifts, 'int32_t', 'log2 of magnitudes')}}};\n")
    level_t = level_type(s)  # the product is a step: it fits the level's type (check_controller)
    return ("    step *= MULTIPLIER[magnitude];\n",
            f"static const {level_t} MULTIPLIER[{M}] = {{{c_ints(c.magnitudes, level_t, 'magnitudes')}}};\n")


def controller_core(s: ExportSpec) -> str:
    """Fig. 4.4 on the integer path, shared by the numeric builds: the state's reset, one variable's step
    (Δ's exponent moves by −log2 K_down, 0 or log2 K_up) and the decoding of a decision index."""
    c, n, p = s.front.controller, s.front.n_vars, s.name
    top = c.resolution - 1
    moves = [-int(math.log2(c.K_down)), 0, int(math.log2(c.K_up))]
    adaptive = c.mode == "adaptive"
    exponent, run = run_length_c(s)
    decode = decode_c(s)
    delta = (f"""    {{
        int32_t m = {exponent};
        s->shift[j] += m < 0 ? {moves[0]} : (m > 0 ? {moves[2]} : 0);
        if (s->shift[j] < SHIFT_MIN) s->shift[j] = SHIFT_MIN;
        if (s->shift[j] > SHIFT_MAX) s->shift[j] = SHIFT_MAX;
    }}
""" if adaptive else "")
    level_t = level_type(s)
    multiply, table = _magnitude_c(s)
    return f"""static const {level_t} LEVEL0[{n}] = {{{c_ints(c.fresh(1).level[0], level_t, "the initial level")}}};
{table}#define TOP (({level_t}){top})  /* the highest level, R - 1 */
#define SHIFT0 {int(math.log2(c.initial_delta))}
#define SHIFT_MIN {int(math.log2(c.delta_min))}
#define SHIFT_MAX {int(math.log2(c.delta_max))}

{reset_c(s, "shift", "SHIFT0")}
/* Fig. 4.4 for variable j: Delta_n = Delta_(n-1) K^(e_n e_(n-1)) as a shift of the exponent, clipped;
 * A_n = A_(n-1) + e_n * multiplier * Delta_n levels, clipped to [0, R - 1]. */
static void control({p}_state *s, int32_t j, int32_t e, int32_t magnitude) {{
    {level_t} step, level;
{run}{delta}    s->e_prev[j] = e;
    step = ({level_t})1 << s->shift[j];
{multiply}    level = e > 0 ? s->level[j] + step : s->level[j] - step;
    s->level[j] = level < 0 ? 0 : (level > TOP ? TOP : level);
    (void)magnitude;
}}

void {p}_apply({p}_state *s, int32_t a) {{
{decode}}}
"""
