"""The fixed-point build of :mod:`sb3_adelta.export`: int32 in, int32 out, no floating point anywhere.

Numbers are Q formats: a value v is the integer round(v · 2^frac). The formats are chosen from the
observation ranges when the code is written and listed in the header:

- **Observations** (``NAME_OBS_FRAC``): entry i has ``frac = min(30, 30 − ceil(log2 bound_i))``, so any value
  within its bound fits in 31 bits; an entry without a bound is given ±64 times the scale the basis divides
  it by (±2^15 if the basis does not read it). The caller converts, saturating to int32.
- **Actions** (``NAME_ACTION_FRAC``): A of variable j in the format of its observation entry, computed from
  the level with integers only and rounded to nearest: ``low_q + round(level · span_q / (R − 1))`` counted
  from the nearer bound, so both bounds and the mirror image are exact.
- **RBF features** in Q30: the distance z = x / scale − centre in Q24 (saturated), exp(−z²/2σ²) as
  2^(−v) with v in Q24, 2^(−fraction) from a 129-entry table with linear interpolation (relative error
  ≤ 2^-18), then a shift by the integer part; the grid products in Q30 with rounding.
- **Polynomial features** in Q16: the scaled variables in Q16 (the bicycle's ψ̄ from ψ in ψ's format), each
  term a product of them in Q16, each step saturated to int32 (terms up to ±32768).
- **The decision**: the weight differences w_a − w_0 (a decoupled Q: each head's w_{j,1} − w_{j,0}) in a
  format with |w_q| < 2^24, products φ · w summed in int64 (shifted right when more than 128 features could
  overflow the sum), the bias in the sum's format.

Right shifts of negative numbers are arithmetic (floor), as gcc, clang and the usual MCU compilers
implement them. :func:`fixed_q_bound` bounds the error of Q_a − Q_0 against float64.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sb3_adelta.export.csource import (
    ExportSpec,
    c_ints,
    controller_core,
    controller_operations,
    decision_rows,
    factor_table_c,
    polynomial_sources,
    skewed_actions,
    state_struct,
    weight_differences,
)
from sb3_adelta.linear.basis import Basis, BicycleBasis, PolynomialBasis, RBFBasis

__all__ = ["MAX_FIXED_RESOLUTION", "FixedFormats", "action_q", "check_fixed", "fixed_formats", "fixed_header",
           "fixed_operations", "fixed_q_bound", "fixed_source"]

MAX_FIXED_RESOLUTION = 1 << 24  # level · span_q stays within int64
RBF_FRAC, POLY_FRAC, PHI_RBF, EXP_TABLE_BITS = 24, 16, 30, 7  # z's formats, the RBF features', the table's


@dataclass(frozen=True)
class FixedFormats:
    """The Q formats of one fixed-point export."""

    obs_frac: tuple[int, ...]  # per entry of the full observation (plant, then A, Δ, e_prev as observed)
    action_frac: tuple[int, ...]  # per action variable
    phi_frac: int  # the features' format: 30 (RBF) or 16 (polynomial)
    weight_frac: int  # the weight differences' format
    product_shift: int  # right shift of each φ · w before the sum


def _frac(bound: float) -> int:
    return int(min(30, 30 - math.ceil(math.log2(bound))))


def _basis_scales(basis: Basis, d: int) -> NDArray[np.float64]:
    """Per observation entry, the scale the basis divides it by (nan where it does not read it)."""
    out = np.full(d, np.nan)
    if isinstance(basis, RBFBasis):
        for dim, scale in zip(basis.dims, basis.scales, strict=True):
            out[dim] = scale
    elif isinstance(basis, PolynomialBasis):  # the bicycle's ψ and ψ̄ share an entry: the smaller scale
        for dim, scale in zip(polynomial_sources(basis), basis.scales, strict=True):
            if dim >= 0:
                out[dim] = scale if np.isnan(out[dim]) else min(out[dim], scale)
    return out


def fixed_formats(s: ExportSpec) -> FixedFormats:
    """The Q formats for ``s``: from the observation space's bounds, the basis and the weights."""
    space = s.front.observation_space
    bound = np.maximum(np.abs(space.low.astype(np.float64)), np.abs(space.high.astype(np.float64)))
    scales = _basis_scales(s.basis, len(bound))
    unbounded = ~np.isfinite(bound)
    bound[unbounded] = np.where(np.isnan(scales[unbounded]), 2.0**15, 64 * np.nan_to_num(scales[unbounded]))
    obs_frac = tuple(_frac(max(b, 2.0**-30)) for b in bound)
    c, n, d = s.front.controller, s.front.n_vars, s.plant_dim
    if "action" in s.front.observe:
        action_frac = obs_frac[d : d + n]
    else:
        action_frac = tuple(_frac(max(abs(lo), abs(hi))) for lo, hi in zip(c.low, c.high, strict=True))
    w, _ = decision_rows(s)
    largest = float(np.abs(w).max(initial=0.0))
    weight_frac = 23 - math.ceil(math.log2(largest)) if largest > 0 else 0  # |w_q| ≤ 2^23
    k = s.basis.n_features
    product_shift = max(0, math.ceil(math.log2(k)) - 7)  # k · 2^31 · 2^24 >> shift < 2^62
    phi = PHI_RBF if isinstance(s.basis, RBFBasis) else POLY_FRAC
    return FixedFormats(obs_frac, tuple(action_frac), phi, weight_frac, product_shift)


def check_fixed(s: ExportSpec) -> None:
    """What the fixed-point build needs beyond the float32 one."""
    c = s.front.controller
    if c.resolution > MAX_FIXED_RESOLUTION:
        raise ValueError(f"the fixed-point build needs resolution <= 2**24 (level · span in int64), got {c.resolution}")
    if isinstance(s.basis, RBFBasis) and not 0.01 <= s.basis.sigma2:
        raise ValueError(f"the fixed-point build needs sigma2 >= 0.01 (its exponent table), got {s.basis.sigma2}")
    if not isinstance(s.basis, (RBFBasis, PolynomialBasis)):
        raise ValueError(f"the export implements RBFBasis and PolynomialBasis, got {type(s.basis).__name__}")


def _q(value: Any, frac: int, what: str, limit: int = 2**63) -> NDArray[np.int64]:
    """round(value · 2^frac) as int64, refused (naming ``what`` and the first value out of range) unless every
    entry is below ``limit`` in magnitude: the range its C expression holds (2^63: an int64 constant)."""
    v = np.asarray(value, dtype=np.float64)
    with np.errstate(over="ignore", invalid="ignore"):
        q = np.rint(np.ldexp(v, frac))
    bad = ~(np.abs(q) < limit)  # true for inf and nan too
    if bad.any():
        raise ValueError(f"{what} holds {float(v[bad].reshape(-1)[0])!r}, too large for the fixed-point build: "
                         f"round(v * 2^{frac}) must stay within ±2^{int(math.log2(limit))}")
    return q.astype(np.int64)


def _multiplier(ratio: float, what: str) -> tuple[int, int]:
    """(m, shift) with m / 2^shift ≈ ratio and 2^30 ≤ m < 2^31: x · m >> shift is x · ratio in int64 (a
    shift of at most 62, which int64 can take; beyond it x · ratio is below one unit for every x)."""
    shift = 30 - math.floor(math.log2(ratio))
    m = round(ratio * 2.0**shift)
    if m >= 2**31:
        shift, m = shift - 1, round(ratio * 2.0 ** (shift - 1))
    if not 0 <= shift <= 62:
        raise ValueError(f"{what} scales an observation by {ratio:.6g} in the fixed-point build, which needs a "
                         f"factor in [2^-32, 2^30]")
    return m, shift


def fixed_header(s: ExportSpec, f: FixedFormats) -> str:
    n, N, p = s.front.n_vars, s.name.upper(), s.name
    obs_frac = c_ints(f.obs_frac[: s.plant_dim], "int32_t", "the observation formats")
    action_frac = c_ints(f.action_frac, "int32_t", "the action formats")
    return f"""/* {p}.h: a learned adaptive-delta controller, exported by sb3-adelta (fixed-point build: no
 * floating point). Observations and actions are int32 Q formats: v is round(v * 2^frac), with the
 * fracs below. One call per control step: {p}_step(&state, observation, action). */
#ifndef {N}_H
#define {N}_H
#include <stdint.h>

#define {N}_OBS_DIM {s.plant_dim}   /* int32 entries of the plant's observation */
#define {N}_N_VARS {n}    /* action variables */
#define {N}_N_ACTIONS {int(s.front.action_space.n)} /* decisions the policy chooses among */
#define {N}_OBS_FRAC {{{obs_frac}}}    /* observation entry i is round(x * 2^frac[i]) */
#define {N}_ACTION_FRAC {{{action_frac}}}  /* action j is round(A * 2^frac[j]) */

{state_struct(s)}

void {p}_reset({p}_state *s);
int32_t {p}_decide(const {p}_state *s, const int32_t obs[{N}_OBS_DIM]);
void {p}_apply({p}_state *s, int32_t a);
void {p}_action(const {p}_state *s, int32_t action[{N}_N_VARS]);
void {p}_step({p}_state *s, const int32_t obs[{N}_OBS_DIM], int32_t action[{N}_N_VARS]);

#endif
"""


def fixed_source(s: ExportSpec, f: FixedFormats) -> str:
    return "\n".join([
        f"/* {s.name}.c: exported by sb3-adelta (fixed point); see {s.name}.h. */", f'#include "{s.name}.h"', "",
        _saturate_c(), controller_core(s), _action_c(s, f), _features_c(s, f), _policy_c(s, f), ""])


def _saturate_c() -> str:
    return """static int32_t sat32(int64_t v) {
    return v > INT32_MAX ? INT32_MAX : (v < INT32_MIN ? INT32_MIN : (int32_t)v);
}
"""


def _action_c(s: ExportSpec, f: FixedFormats) -> str:
    """A_q from the level: integers only, rounded to nearest, from the nearer bound (a skewed grid: a
    table of A_q per level)."""
    c, n, p = s.front.controller, s.front.n_vars, s.name
    if c.skew is not None:
        table = action_q(c, np.arange(c.resolution)[:, None].repeat(n, axis=1), f.action_frac).T
        rows = ", ".join("{" + c_ints(row, "int32_t", "the skewed grid's actions") + "}" for row in table)
        # the comment is fixed text: a skew's spec may be a user's callable, whose repr is arbitrary text
        return f"""/* A_q of every level of the skewed grid */
static const int32_t A_TABLE[{n}][{c.resolution}] = {{{rows}}};

void {p}_action(const {p}_state *s, int32_t action[{n}]) {{
    int32_t j;
    for (j = 0; j < {n}; ++j) action[j] = A_TABLE[j][s->level[j]];
}}
"""
    low = c_ints(_q(c.low * 2.0 ** np.array(f.action_frac), 0, "the action's low bounds"), "int64_t", "LOW_Q")
    high = c_ints(_q(c.high * 2.0 ** np.array(f.action_frac), 0, "the action's high bounds"), "int64_t", "HIGH_Q")
    return f"""static const int64_t LOW_Q[{n}] = {{{low}}};
static const int64_t HIGH_Q[{n}] = {{{high}}};

void {p}_action(const {p}_state *s, int32_t action[{n}]) {{
    int32_t j;
    for (j = 0; j < {n}; ++j) {{
        int64_t k = s->level[j], span = HIGH_Q[j] - LOW_Q[j];
        action[j] = (int32_t)(2 * k <= TOP ? LOW_Q[j] + (k * span + TOP / 2) / TOP
                                           : HIGH_Q[j] - ((TOP - k) * span + TOP / 2) / TOP);
    }}
}}
"""


def action_q(controller: Any, levels: NDArray, action_frac: tuple[int, ...]) -> NDArray[np.int64]:
    """The fixed-point build's A for ``levels`` (rows × variables), with Python integers: its reference
    (a skewed grid: the Python controller's A of each level, rounded to its Q format)."""
    k = np.asarray(levels, dtype=np.int64)
    if controller.skew is not None:
        table = np.rint(skewed_actions(controller) * 2.0 ** np.array(action_frac)[:, None]).astype(np.int64)
        return table[np.arange(controller.n_vars), k]
    top = controller.resolution - 1
    low = np.rint(controller.low * 2.0 ** np.array(action_frac)).astype(np.int64)
    high = np.rint(controller.high * 2.0 ** np.array(action_frac)).astype(np.int64)
    span = high - low
    return np.where(2 * k <= top, low + (k * span + top // 2) // top, high - ((top - k) * span + top // 2) // top)


def fixed_operations(s: ExportSpec) -> dict[str, dict[str, int]]:
    """The fixed-point step's integer arithmetic (``mul`` are 64-bit products of 32-bit values)."""
    b, f = s.basis, s.front
    n_actions, k = int(f.action_space.n), b.n_features
    if isinstance(b, RBFBasis):
        sizes = [len(c) for c in b.centers]
        pairs = sum(sizes)
        grid = sum(math.prod(sizes[: i + 1]) for i in range(1, len(sizes)))
        # per (dimension, centre): the scaled distance (1 mul, 1 shift, 1 sub, 2 compares), v (2 mul, 2 shift),
        # the table (1 compare, 3 shift/mask, 1 sub, 1 mul, 1 shift, 1 sub, 1 shift); per grid product 1 mul,
        # 1 add, 1 shift
        features = {"mul": 4 * pairs + grid, "add": 4 * pairs + grid, "shift": 9 * pairs + grid, "compare": 3 * pairs}
    else:
        n_vars, mults = b.exponents.shape[1], int(b.exponents.sum())
        features = {"mul": n_vars + mults, "shift": n_vars + mults, "compare": 2 * (n_vars + mults)}
    rows = n_actions - 1 if s.heads is None else len(s.heads)  # the rows summed: actions 1.. or the heads
    decision = {"mul": rows * k, "add": rows * k, "shift": rows * k, "compare": rows}
    # A from the level: 1 compare, 1 mul, 2 add, 1 division by the constant R − 1 per variable
    controller = {"int": controller_operations(s), "mul": f.n_vars, "add": 2 * f.n_vars, "div": f.n_vars,
                  "compare": f.n_vars}
    return {"features": features, "decision": decision, "controller": controller}


def _features_c(s: ExportSpec, f: FixedFormats) -> str:
    b = s.basis
    return _rbf_c(b, f) if isinstance(b, RBFBasis) else _polynomial_c(b, f)


def _exp_table() -> list[int]:
    """2^(−i/128) in Q30 for i = 0 … 128."""
    n = 1 << EXP_TABLE_BITS
    return [round(2.0 ** (-i / n) * 2**30) for i in range(n + 1)]


def _rbf_c(b: RBFBasis, f: FixedFormats) -> str:
    sizes = [len(c) for c in b.centers]
    dims, scales, centres = b.flat_pairs
    mults = [_multiplier(2.0 ** (RBF_FRAC - f.obs_frac[d]) / sc,
                         f"the RBF scale {float(sc)!r} of observation entry {d}")
             for d, sc in zip(dims, scales, strict=True)]
    # sat32(x · m >> shift − centre) in int64: |x · m >> shift| < 2^62, so the centres stay below 2^62 too
    centres_q = _q(centres, RBF_FRAC, "RBF_CENTRE (the RBF centres over their scales)", limit=2**62)
    table = c_ints(_exp_table(), "int32_t", "EXP2_TABLE")
    total = sum(sizes)
    k_exp = round(math.log2(math.e) / (2 * b.sigma2) * 2**16)  # v = z² · log2(e) / 2σ², Q16
    lines = [
        f"static const int32_t RBF_DIM[{total}] = {{{c_ints(dims, 'int32_t', 'the RBF dims')}}};",
        f"static const int64_t RBF_MUL[{total}] = {{{c_ints([m for m, _ in mults], 'int64_t', 'RBF_MUL')}}};",
        f"static const int32_t RBF_SHIFT[{total}] = {{{c_ints([sh for _, sh in mults], 'int32_t', 'RBF_SHIFT')}}};",
        f"static const int64_t RBF_CENTRE[{total}] = {{{c_ints(centres_q, 'int64_t', 'RBF_CENTRE')}}};  /* Q24 */",
        f"static const int32_t EXP2_TABLE[{(1 << EXP_TABLE_BITS) + 1}] = {{{table}}};  /* Q30 */",
        f"#define N_FEATURES {b.n_features}", "",
        "/* exp(-z^2 / 2 sigma^2) in Q30 for z in Q24: 2^-v, v in Q24, from the table and a shift */",
        "static int32_t gauss(int32_t z) {",
        f"    int64_t v = ((((int64_t)z * z) >> {RBF_FRAC}) * {k_exp}) >> 16;",
        "    int64_t n = v >> 24, frac = v & 0xFFFFFF, i, t;",
        "    if (n >= 31) return 0;",
        f"    i = frac >> {24 - EXP_TABLE_BITS};",
        f"    t = EXP2_TABLE[i] - (((EXP2_TABLE[i] - EXP2_TABLE[i + 1]) * (frac & {(1 << (24 - EXP_TABLE_BITS)) - 1}))"
        f" >> {24 - EXP_TABLE_BITS});",
        "    return (int32_t)(t >> n);", "}", "",
        "static void features(const int32_t *x, int32_t *phi) {",
        f"    int32_t e[{total}];", f"    int32_t *g = phi + {int(b.constant)};", "    int32_t i, k, n;",
        f"    for (i = 0; i < {total}; ++i)",
        "        e[i] = gauss(sat32((((int64_t)x[RBF_DIM[i]] * RBF_MUL[i]) >> RBF_SHIFT[i]) - RBF_CENTRE[i]));",
        f"    for (i = 0; i < {sizes[0]}; ++i) g[i] = e[i];", f"    n = {sizes[0]};"]
    start = sizes[0]
    for m in sizes[1:]:
        lines += ["    for (i = n - 1; i >= 0; --i)",
                  f"        for (k = {m} - 1; k >= 0; --k) g[i * {m} + k] = "
                  f"(int32_t)(((int64_t)g[i] * e[{start} + k] + (1 << 29)) >> 30);", f"    n *= {m};"]
        start += m
    lines += ["    (void)n;", *(["    phi[0] = 1 << 30;"] if b.constant else []), "}", ""]
    return "\n".join(lines)


def _polynomial_c(b: PolynomialBasis, f: FixedFormats) -> str:
    """The scaled variables in Q16, then each term as saturating Q16 products."""
    n_vars = b.exponents.shape[1]
    bicycle = isinstance(b, BicycleBasis)
    source = polynomial_sources(b)
    mults = [(0, 0) if src < 0 else _multiplier(2.0 ** (POLY_FRAC - f.obs_frac[src]) / sc,
                                                f"the polynomial scale {float(sc)!r} of variable {j}")
             for j, (src, sc) in enumerate(zip(source, b.scales, strict=True))]
    psi_bar = ""
    if bicycle:  # ψ̄ = ±π − ψ, in ψ's format before scaling
        pi_q = int(_q(math.pi, f.obs_frac[5], "pi in the format of psi"))
        psi_bar = f"        if (j == 5) v = (x[5] > 0 ? {pi_q} : (x[5] < 0 ? -{pi_q} : 0)) - v;\n"
    return "\n".join([
        f"static const int32_t SOURCE[{n_vars}] = {{{c_ints(source, 'int32_t', 'the sources')}}};  /* -1: zero */",
        f"static const int64_t VAR_MUL[{n_vars}] = {{{c_ints([m for m, _ in mults], 'int64_t', 'VAR_MUL')}}};",
        f"static const int32_t VAR_SHIFT[{n_vars}] = {{{c_ints([sh for _, sh in mults], 'int32_t', 'VAR_SHIFT')}}};",
        f"#define N_FEATURES {b.n_features}", factor_table_c(b), "",
        "static void features(const int32_t *x, int32_t *phi) {",
        f"    int32_t z[{n_vars}];", "    int32_t t, j, p;",
        f"    for (j = 0; j < {n_vars}; ++j) {{",
        "        int64_t v = SOURCE[j] >= 0 ? x[SOURCE[j]] : 0;",
        psi_bar + "        z[j] = sat32((v * VAR_MUL[j]) >> VAR_SHIFT[j]);  /* Q16 */",
        "    }",
        "    for (t = 0; t < N_FEATURES; ++t) {",
        "        int32_t term = 1 << 16;",
        "        for (j = 0; j < WIDTH; ++j)",
        "            for (p = 0; p < FACTOR[t][j][1]; ++p) term = sat32(((int64_t)term * z[FACTOR[t][j][0]]) >> 16);",
        "        phi[t] = term;", "    }", "}", ""])


def _policy_c(s: ExportSpec, f: FixedFormats) -> str:
    fr, p, n, d = s.front, s.name, s.front.n_vars, s.plant_dim
    n_actions = int(fr.action_space.n)
    w, b = decision_rows(s)
    acc_frac = f.phi_frac + f.weight_frac - f.product_shift
    decoupled = s.heads is not None
    wq = _q(w, f.weight_frac, "HEAD (each head's weight differences w_j1 - w_j0)" if decoupled
            else "WEIGHT (the weight differences w_a - w_0)", limit=2**24)
    # the sum of k products below 2^62 and the bias below 2^61 stay within int64
    bq = _q(b, acc_frac, "BIAS (the model's bias differences, in the format of the sum beside its weights)",
            limit=2**61)
    observed, offset = [], d
    for name in fr.observe:  # A, Δ, e_prev in their observation formats
        if name == "action":
            observed.append(f"    for (j = 0; j < {n}; ++j) x[{offset} + j] = a[j];")
        elif name == "delta":  # 2^shift · 2^frac: a left shift, or for Δmax beyond 2^30 a rounding right shift
            frac = f.obs_frac[offset]
            scaled = (f"((int64_t)1 << s->shift[j]) << {frac}" if frac >= 0 else
                      f"(((int64_t)1 << s->shift[j]) + ((int64_t)1 << {-frac - 1})) >> {-frac}")
            observed += [f"    for (j = 0; j < {n}; ++j)", f"        x[{offset} + j] = sat32({scaled});"]
        else:
            observed += [f"    for (j = 0; j < {n}; ++j)",
                         f"        x[{offset} + j] = s->e_prev[j] * ((int32_t)1 << {f.obs_frac[offset]});"]
        offset += n
    prologue = [
        f"int32_t {p}_decide(const {p}_state *s, const int32_t obs[{d}]) {{",
        f"    int32_t x[{offset}], a[{n}], phi[N_FEATURES];",
        f"    int32_t j, k, {'' if decoupled else 'action, '}choice = 0;",
        *([] if decoupled else ["    int64_t best = 0;"]),
        f"    for (j = 0; j < {d}; ++j) x[j] = obs[j];",
        f"    {p}_action(s, a);", *observed, "    (void)a;", "    features(x, phi);"]
    if decoupled:
        rows = ", ".join("{" + c_ints(r, "int32_t", "HEAD") + "}" for r in wq)
        decide = [
            "/* a decoupled Q: head j decides bit j of the decision index (the most significant first) by the sign",
            f" * of Q_j(s, 1) - Q_j(s, 0) (weights in Q{f.weight_frac}, the sum in Q{acc_frac}) */",
            f"static const int32_t HEAD[{len(wq)}][N_FEATURES] = {{{rows}}};", "",
            *prologue,
            f"    for (j = 0; j < {len(wq)}; ++j) {{  /* a tie goes to choice 0, as in Python */",
            "        int64_t q = 0;",
            "        for (k = 0; k < N_FEATURES; ++k)",
            f"            q += ((int64_t)phi[k] * HEAD[j][k]) >> {f.product_shift};",
            "        choice = 2 * choice + (q > 0);", "    }", "    return choice;", "}", ""]
    else:
        rows = ", ".join("{" + c_ints(r, "int32_t", "WEIGHT") + "}" for r in wq)
        decide = [
            f"/* Q_a - Q_0 for a >= 1 (weights in Q{f.weight_frac}, the sum in Q{acc_frac}) */",
            f"static const int32_t WEIGHT[{n_actions - 1}][N_FEATURES] = {{{rows}}};",
            f"static const int64_t BIAS[{n_actions - 1}] = {{{c_ints(bq, 'int64_t', 'BIAS')}}};", "",
            *prologue,
            f"    for (action = 1; action < {n_actions}; ++action) {{  /* ties go to the lowest action */",
            "        int64_t q = BIAS[action - 1];",
            "        for (k = 0; k < N_FEATURES; ++k)",
            f"            q += ((int64_t)phi[k] * WEIGHT[action - 1][k]) >> {f.product_shift};",
            "        if (q > best) { best = q; choice = action; }", "    }", "    return choice;", "}", ""]
    return "\n".join([
        *decide,
        f"void {p}_step({p}_state *s, const int32_t obs[{d}], int32_t action[{n}]) {{",
        f"    {p}_apply(s, {p}_decide(s, obs));", f"    {p}_action(s, action);", "}"])


def _linear_terms(basis: PolynomialBasis, phi: NDArray, obs: NDArray) -> NDArray[np.float64]:
    """The scaled variables: the features of the terms with one variable to the first power (every
    variable has one in the bicycle's bases and in the full polynomials), else obs / scales."""
    e = basis.exponents
    out = np.asarray(obs, dtype=np.float64).reshape(len(phi), -1)[:, : e.shape[1]] / np.array(basis.scales)
    for j in range(e.shape[1]):
        unit = np.flatnonzero((e[:, j] == 1) & (e.sum(axis=1) == 1))
        if len(unit):
            out[:, j] = phi[:, unit[0]]
    return out


def fixed_q_bound(basis: Basis, weights: NDArray, bias: NDArray, obs: NDArray, formats: FixedFormats) -> NDArray:
    """Per observation, a bound on how far the fixed-point Q_a − Q_0 can be from float64's; the build may
    pick another action only where two Q-values are closer than twice this.

    Σ_k |w_k| e_k + Σ_k |φ_k| 2^-(wf+1) + (k + 1) · 2^-(sum format), with each feature's error e_k:
    RBF, n_d factors of relative error ≤ 2^-15 each (table ≤ 2^-18, and the distance's rounding
    and the observation's quantisation scaled by z/σ²) plus n_d · 2^-29; polynomial, each factor's
    quantisation and each product's rounding (2^-15 each, times the rest of the term) plus 2^-16.
    """
    phi = basis.features(obs)
    if isinstance(basis, RBFBasis):
        n_d = len(basis.centers)
        err = phi * n_d * 2.0**-15 + n_d * 2.0**-29
    else:
        e = basis.exponents
        z = np.abs(_linear_terms(basis, phi, obs)) + 2.0**-16  # (n, variables)
        # per term: Σ_f p_f |z_f|^(p_f − 1) Π_{g ≠ f} |z_g|^p_g (a factor's error times the rest of the term)
        # plus one rounding per multiplication times the whole term's scale
        full = np.prod(z[:, None, :] ** e[None, :, :], axis=2)  # (n, terms)
        partial = np.sum(e[None, :, :] * full[:, :, None] / z[:, None, :], axis=2)
        err = (partial + e.sum(axis=1)[None, :] * np.prod((z[:, None, :] + 1) ** e[None, :, :], axis=2)) * 2.0**-15
        err += 2.0**-16
    w, b = weight_differences(weights, bias)
    acc = 2.0 ** -(formats.phi_frac + formats.weight_frac - formats.product_shift)
    per_action = err @ np.abs(w).T + np.abs(phi) @ np.full(w.shape, 2.0 ** -(formats.weight_frac + 1)).T
    return (per_action + (basis.n_features + 1) * acc).max(axis=1)
