r"""Controller synthesis from any vs_model plant: P, deadbeat, RST (polynomial pole placement).

Controllers are written  S(z^-1) u = T(z^-1) r - R(z^-1) y  (S[0] = 1). For a plant B/A:

1. Split B = B+ B- and A = A+ A-: B+ and A+ hold the zeros and poles inside the circle
   |z| < cancel_radius (compensated, as the paper does), B- holds the delay and the other zeros
   (the camera's zero at z = -1 stays in the loop), A- the other poles (the integrator).
2. Add (1 - z^-1)^l to S so that the loop has the integrators the reference needs
   (deadbeat: 1 for a step, 2 for a ramp, minus those the plant already has; RST: one more
   when an integrator is asked for).
3. Solve the Diophantine equation  A- (1 - z^-1)^l S' + B- R' = C  for the minimal-degree S', R',
   with C = 1 for deadbeat (every closed-loop pole at the origin) or the second-order target.
4. S = B+ (1 - z^-1)^l S',  R = A+ R'. Deadbeat feeds back the error (T = R); RST has
   T = A+ C(1) / B-(1), so the reference sees the target C with unit static gain.

The closed loop is then y/r = B- R' (deadbeat, a finite impulse response: it settles in
deg(B- R') samples) or B- C(1) / (B-(1) C) (RST).

The paper's "natural period omega_n T = 10" (Fig. 12 and 14): read literally (omega_n = 10/T)
the target's natural frequency is above the Nyquist frequency (pi/T), and the paper says that a
*higher* value makes the loop *slower*. Both fit only the reading N = 1 / (omega_n T) = 10, a
natural period of N sampling periods per radian: omega_n = 1 / (N T), 50 rad/s at 500 Hz, whose
2 % settling time 4 / (xi omega_n) = 0.11 s matches the "approximately 0.1 s" of Fig. 12.
That is what `natural_period` means here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vs_model.errors import ModelError
from vs_model.transfer import DiscreteTransfer, from_z_roots, padd, pmul, shift, trim

UNIT_DAMPING = 1.0 / math.sqrt(2.0)


@dataclass(frozen=True)
class PlantFactors:
    """B = gain * B+ * B-,  A = A+ * A-; B- includes the delay z^-d."""

    b_plus: np.ndarray
    b_minus: np.ndarray
    a_plus: np.ndarray
    a_minus: np.ndarray
    gain: float
    integrators: int


def factor(plant: DiscreteTransfer, cancel_radius: float = 0.9) -> PlantFactors:
    """Split the plant into the part the controller compensates and the part it keeps."""
    if not 0.0 < cancel_radius <= 1.0:
        raise ModelError(f"cancel radius must be in (0, 1], got {cancel_radius}")
    d = plant.input_delay()
    b = plant.num[d:]
    gain = float(b[0])
    zeros = plant.zeros()
    keep = np.abs(zeros) < cancel_radius
    b_plus = from_z_roots(zeros[keep])
    b_minus = shift(from_z_roots(zeros[~keep]), d)
    poles = np.roots(plant.den).astype(complex) if plant.den.size > 1 else np.zeros(0, complex)
    integ = np.abs(poles - 1.0) < 1e-6
    stable = (np.abs(poles) < cancel_radius) & ~integ
    return PlantFactors(
        b_plus=b_plus,
        b_minus=b_minus,
        a_plus=from_z_roots(poles[stable]),
        a_minus=from_z_roots(poles[~stable]),
        gain=gain,
        integrators=int(np.count_nonzero(integ)),
    )


def solve_diophantine(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimal-degree S', R' with a S' + b R' = c (polynomials in z^-1, b[0] = 0 allowed)."""
    a, b, c = trim(a, 1e-14), trim(b, 1e-14), trim(c, 1e-14)
    na, nb, nc = a.size - 1, b.size - 1, c.size - 1
    ns = max(nb - 1, nc - na, 0)
    nr = max(na - 1, 0)
    rows = max(na + ns, nb + nr, nc) + 1
    m = np.zeros((rows, ns + 1 + nr + 1))
    for j in range(ns + 1):
        m[j : j + na + 1, j] = a
    for j in range(nr + 1):
        m[j : j + nb + 1, ns + 1 + j] = b
    rhs = np.zeros(rows)
    rhs[: nc + 1] = c
    sol, *_ = np.linalg.lstsq(m, rhs, rcond=None)
    if np.max(np.abs(m @ sol - rhs)) > 1e-8 * max(1.0, np.max(np.abs(rhs))):
        raise ModelError(
            "no controller places these poles: the plant's kept poles and zeros share a root"
        )
    return sol[: ns + 1], sol[ns + 1 :]


@dataclass(frozen=True)
class Controller:
    """S u = T r - R y, coefficients in ascending powers of z^-1, S[0] = 1."""

    kind: str
    s: np.ndarray
    r: np.ndarray
    t: np.ndarray
    dt: float
    plant: DiscreteTransfer | None = None

    def characteristic(self, plant: DiscreteTransfer | None = None) -> np.ndarray:
        """A S + B R on the given plant (the design plant by default)."""
        p = plant or self.plant
        if p is None:
            raise ModelError("no plant to close the loop on")
        return padd(pmul(p.den, self.s), pmul(p.num, self.r))

    def closed_loop(self, plant: DiscreteTransfer | None = None) -> DiscreteTransfer:
        """Reference to output: B T / (A S + B R)."""
        p = plant or self.plant
        assert p is not None
        return DiscreteTransfer(pmul(p.num, self.t), self.characteristic(p), self.dt)

    def poles(self, plant: DiscreteTransfer | None = None) -> np.ndarray:
        """Closed-loop poles (every root of A S + B R, compensated ones included)."""
        ch = self.characteristic(plant)
        ch = np.where(np.abs(ch) < 1e-13 * np.max(np.abs(ch)), 0.0, ch)
        return np.roots(ch).astype(complex) if ch.size > 1 else np.zeros(0, complex)

    def is_stable(self, plant: DiscreteTransfer | None = None) -> bool:
        """Every closed-loop pole strictly inside the unit circle."""
        p = self.poles(plant)
        return bool(np.all(np.abs(p) < 1.0 - 1e-9))

    @property
    def error_feedback(self) -> bool:
        """True when T = R, i.e. the controller acts on e = r - y only."""
        diff = padd(self.r, -self.t)
        return bool(np.max(np.abs(diff)) <= 1e-12 * max(1.0, float(np.max(np.abs(self.r)))))

    def integrators(self) -> int:
        """How many factors (1 - z^-1) S contains."""
        s, n = self.s.copy(), 0
        while s.size > 1 and abs(np.sum(s)) < 1e-9 * np.sum(np.abs(s)):
            s = np.polydiv(s[::-1], np.array([-1.0, 1.0]))[0][::-1]
            n += 1
        return n

    def difference_equation(self, gain: float | None = None) -> str:
        """The law written like the paper's eq. (3); with `gain` K, R and T are shown times K."""

        def past(coefs: np.ndarray, sym: str, start: int, sign: float) -> list[str]:
            out = []
            for i, c in enumerate(coefs[start:], start):
                c = sign * c
                if abs(c) < 1e-12:
                    continue
                lag = f"[k-{i}]" if i else "[k]"
                mag = "" if abs(abs(c) - 1.0) < 1e-12 else _fmt(abs(c)) + " "
                out.append(f"{'-' if c < 0 else '+'} {mag}{sym}{lag}")
            return out

        scale = gain if gain else 1.0
        head = past(self.s, "u", 1, -1.0)
        if self.error_feedback:
            body = past(self.r * scale, "e", 0, 1.0)
        else:
            body = past(self.t * scale, "r", 0, 1.0) + past(self.r * scale, "y", 0, -1.0)
        inner = " ".join(body).lstrip("+ ")
        if body and body[0].startswith("-"):
            inner = "-" + inner[1:]
        law = f"(1/K)({inner})" if gain else inner
        terms = " ".join(head).lstrip("+ ")
        if head and head[0].startswith("-"):
            terms = "-" + terms[1:]
        rhs = f"{terms} + {law}" if head else law
        return f"u[k] = {rhs}" + (f"   with K = {_fmt(gain)}" if gain else "")


def _fmt(x: float) -> str:
    """A coefficient, as a short fraction when it is one."""
    from fractions import Fraction

    f = Fraction(x).limit_denominator(64)
    if abs(float(f) - x) < 1e-9 * max(1.0, abs(x)):
        return str(f.numerator) if f.denominator == 1 else f"{f.numerator}/{f.denominator}"
    return f"{x:.6g}"


def _assemble(
    kind: str,
    plant: DiscreteTransfer,
    f: PlantFactors,
    l_extra: int,
    c: np.ndarray,
    error_feedback: bool,
) -> Controller:
    integ = np.ones(1)
    for _ in range(l_extra):
        integ = pmul(integ, [1.0, -1.0])
    s1, r1 = solve_diophantine(pmul(f.a_minus, integ), f.b_minus, c)
    s = pmul(pmul(f.b_plus * f.gain, integ), s1)
    r = pmul(f.a_plus, r1)
    if error_feedback:
        t = r.copy()
    else:
        t = f.a_plus * (float(np.sum(c)) / float(np.sum(f.b_minus)))
    if abs(s[0]) < 1e-12:
        raise ModelError(f"{kind} controller would be non-causal (S[0] = 0)")
    s0 = s[0]
    return Controller(
        kind, trim(s / s0, 1e-13), trim(r / s0, 1e-13), trim(t / s0, 1e-13), plant.dt, plant
    )


def deadbeat(
    plant: DiscreteTransfer, reference: str = "step", cancel_radius: float = 0.9
) -> Controller:
    """Deadbeat controller tracking a step or a ramp with zero error after finitely many samples."""
    need = {"step": 1, "ramp": 2}.get(reference)
    if need is None:
        raise ModelError(f"reference must be 'step' or 'ramp', got '{reference}'")
    f = factor(plant, cancel_radius)
    return _assemble("deadbeat", plant, f, max(need - f.integrators, 0), np.ones(1), True)


def second_order_target(natural_frequency: float, damping: float, dt: float) -> np.ndarray:
    """Characteristic polynomial in z^-1 of s^2 + 2 xi wn s + wn^2 mapped by z = exp(s T)."""
    if not (math.isfinite(natural_frequency) and natural_frequency > 0.0):
        raise ModelError(f"natural frequency must be positive, got {natural_frequency} rad/s")
    if not (math.isfinite(damping) and damping > 0.0):
        raise ModelError(f"damping must be positive for a stable target, got {damping}")
    s = np.roots([1.0, 2.0 * damping * natural_frequency, natural_frequency**2])
    return from_z_roots(np.exp(s * dt))


def rst(
    plant: DiscreteTransfer,
    natural_frequency: float | None = None,
    natural_period: float | None = 10.0,
    damping: float = UNIT_DAMPING,
    integrator: bool = False,
    cancel_radius: float = 0.9,
) -> Controller:
    """RST with a second-order target; natural_period N means omega_n = 1 / (N T)."""
    if natural_frequency is None:
        if natural_period is None or not (math.isfinite(natural_period) and natural_period > 0):
            raise ModelError(f"natural period must be positive, got {natural_period} samples")
        natural_frequency = 1.0 / (natural_period * plant.dt)
    c = second_order_target(natural_frequency, damping, plant.dt)
    f = factor(plant, cancel_radius)
    return _assemble("rst", plant, f, 1 if integrator else 0, c, False)


def proportional(gain: float, dt: float, plant: DiscreteTransfer | None = None) -> Controller:
    """u = gain * e."""
    if not math.isfinite(gain):
        raise ModelError(f"proportional gain must be finite, got {gain}")
    k = np.array([float(gain)])
    return Controller("p", np.ones(1), k, k.copy(), dt, plant)
