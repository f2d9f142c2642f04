"""Closed-loop ball-and-beam logs made by code other than the engine.

A held-out check of the measured-data loop: the engine's fit must find effects in logs it did
not make. This simulator shares no code with bbsim. It is written from He Zhen et al. (2007),
eqs. 1-2, in the sign convention of `spec/FORMATS.md` section 1 (positive alpha accelerates the
ball toward +x), and from the effect table of section 2. It uses SciPy's `solve_ivp` (DOP853)
between events: every stick-slip transition of dry friction, every contact change of a play, and
every switch of the (possibly delayed) zero-order-hold input is located and the integration
restarted there.

The rig is the shared synthetic rig's (its manifest is written next to the log): the he2007
plant (m 0.27 kg, r 0.02 m, Ib 4.32e-5, Iw 0.1402 kg m^2, b 0.48976), state feedback
u = -K (s - s_ref) - m g x_ref / b at 0.05 s, with measured positions (sensor effects, Gaussian
noise, then quantisation) and exact tachometer rates, and a 0.1 m square-wave reference of
period 20 s (or steps or a sine: `--reference`).

    python independent_log.py OUT_DIR --seed 7 --t-end 120 --reference steps \
        --effect coulomb_beam:tc=0.015 --effect input_delay:delay=0.03

Effects: viscous_ball c, coulomb_ball f, viscous_beam b, coulomb_beam tc, angle_offset alpha0,
rolling_inertia ratio, backlash a1, input_delay delay, actuator_lag tau, saturation limit,
ball_sensor offset/scale, angle_sensor scale, and one outside the catalogue: bowed_track kappa
(1/m), a track whose ends are raised, so that the ball sees the slope theta - kappa x.

Writes OUT_DIR/log.csv, OUT_DIR/log.toml (the declared nominal model: no effects) and
OUT_DIR/truth.json.
"""

import argparse
import json
import math
import os
import sys

import numpy as np
from scipy.integrate import solve_ivp

PLANT = dict(m=0.27, r=0.02, Ib=4.32e-5, Iw=0.1402, g=9.81, b=0.4897639337839162)
K = np.array([9.0318, 6.1328, 20.0327, 3.5718])
TS = 0.05
SENSORS = dict(x_quantum=1.2210e-4, alpha_quantum=4.9087e-4, x_noise_std=1.5e-4,
               alpha_noise_std=5e-5)

KNOWN = {
    "viscous_ball": {"c"},
    "coulomb_ball": {"f"},
    "viscous_beam": {"b"},
    "coulomb_beam": {"tc"},
    "angle_offset": {"alpha0"},
    "rolling_inertia": {"ratio"},
    "backlash": {"a1"},
    "input_delay": {"delay"},
    "actuator_lag": {"tau"},
    "saturation": {"limit"},
    "ball_sensor": {"offset", "scale"},
    "angle_sensor": {"scale"},
    "bowed_track": {"kappa"},
}

MANIFEST = """# Declared nominal model of the rig; the log (made by independent_log.py, not by the
# engine) may hold effects that are not declared here.
[data]
file = "log.csv"
time_column = "t"
sample_time = 0.05

[signals]
input = "tau"
reference = "x_ref"
outputs = {{ x = "x", alpha = "alpha" }}

[plant]
model = "he2007"
equations = "nonlinear"
m = {m}
r = {r}
Ib = {Ib}
Iw = {Iw}
g = {g}
input_gain = {b}

[controller]
kind = "state_feedback"
sample_time = 0.05
K = [9.0318, 6.1328, 20.0327, 3.5718]
velocity_source = "tachometer"
feedforward = "gravity"

[sensors]
x_quantum = {x_quantum}
alpha_quantum = {alpha_quantum}
x_noise_std = {x_noise_std}
alpha_noise_std = {alpha_noise_std}

[fit]
horizon_s = 1.0
"""


def parse_effect(text):
    """`kind:key=value,key=value` -> (kind, {key: value})."""
    kind, _, rest = text.partition(":")
    if kind not in KNOWN:
        raise ValueError(f"unknown effect kind {kind!r} (known: {', '.join(sorted(KNOWN))})")
    params = {}
    for item in filter(None, rest.split(",")):
        key, _, val = item.partition("=")
        if key not in KNOWN[kind]:
            raise ValueError(f"effect {kind}: unknown key {key!r} (known: {sorted(KNOWN[kind])})")
        params[key] = float(val)
    return kind, params


class Rig:
    """The plant with its effects. Continuous state y = [x, xd, alpha, ad, ua] (ua: the lagged
    input, used only with actuator_lag); discrete modes: the ball's and the beam's friction
    state (+1/-1 sliding that way, 0 stuck) and the play's (+1/-1 in contact on that side,
    0 free, with the held ball-side angle)."""

    def __init__(self, effects):
        self.e = effects
        p = PLANT
        ratio = effects.get("rolling_inertia", {}).get("ratio", 1.0)
        self.M = p["m"] + ratio * p["Ib"] / p["r"] ** 2
        self.J = p["Iw"] + p["Ib"]
        self.c = effects.get("viscous_ball", {}).get("c", 0.0)
        self.f = effects.get("coulomb_ball", {}).get("f", 0.0)
        self.bv = effects.get("viscous_beam", {}).get("b", 0.0)
        self.tc = effects.get("coulomb_beam", {}).get("tc", 0.0)
        self.alpha0 = effects.get("angle_offset", {}).get("alpha0", 0.0)
        self.a1 = effects.get("backlash", {}).get("a1", 0.0)
        self.kappa = effects.get("bowed_track", {}).get("kappa", 0.0)
        self.lag = effects.get("actuator_lag", {}).get("tau", 0.0)
        self.limit = effects.get("saturation", {}).get("limit", math.inf)
        self.ball = 0  # friction mode of the ball
        self.beam = 0  # friction mode of the beam
        self.play = 0  # contact side of the play
        self.held = 0.0  # ball-side angle while the play is free

    def theta(self, y):
        """The angle the ball sees (before the offset)."""
        if self.a1 <= 0.0:
            return y[2]
        if self.play == 0:
            return self.held
        return y[2] - self.play * self.a1

    def applied(self, y, u):
        v = y[4] if self.lag > 0.0 else u
        return min(max(v, -self.limit), self.limit)

    def ball_drive(self, y):
        """Net force on the ball without dry friction (N)."""
        m, g = PLANT["m"], PLANT["g"]
        x, xd, ad = y[0], y[1], y[3]
        slope = self.theta(y) + self.alpha0 - self.kappa * x
        return m * x * ad * ad + m * g * math.sin(slope) - self.c * xd

    def beam_drive(self, y, u):
        """Net torque on the beam without dry friction (N m)."""
        m, g, b = PLANT["m"], PLANT["g"], PLANT["b"]
        x, xd, al, ad = y[0], y[1], y[2], y[3]
        return b * self.applied(y, u) - 2 * m * x * xd * ad + m * g * x * math.cos(al) - self.bv * ad

    def rhs(self, t, y, u):
        x = y[0]
        if self.f > 0.0 and self.ball == 0:
            xdd = 0.0
        else:
            s = self.ball if self.f > 0.0 else 0
            xdd = (self.ball_drive(y) - self.f * s) / self.M
        if self.tc > 0.0 and self.beam == 0:
            add = 0.0
        else:
            s = self.beam if self.tc > 0.0 else 0
            add = (self.beam_drive(y, u) - self.tc * s) / (PLANT["m"] * x * x + self.J)
        uad = (u - y[4]) / self.lag if self.lag > 0.0 else 0.0
        return [y[1], xdd, y[3], add, uad]

    def settle(self, y, u):
        """Modes consistent with the state at an input switch: a stuck body whose net force
        now exceeds its friction starts to slide. Returns the state."""
        y = list(y)
        if self.tc > 0.0 and self.beam == 0:
            T = self.beam_drive(y, u)
            if abs(T) > self.tc:
                self.beam = int(math.copysign(1, T))
        if self.f > 0.0 and self.ball == 0:
            F = self.ball_drive(y)
            if abs(F) > self.f:
                self.ball = int(math.copysign(1, F))
        return y

    def _friction_event(self, body, v, limit, drive):
        """The event of dry friction on `body` ("ball" or "beam": the mode attribute), whose
        velocity is y[v], with friction `limit` and net force or torque without it
        `drive(y)`, and the mode change it makes."""
        mode = getattr(self, body)
        if mode == 0:
            def ev(t, y):
                # Just past the friction (a relative 1e-9), so that the body, once released,
                # accelerates away instead of chattering at the threshold.
                return abs(drive(y)) - limit * (1.0 + 1e-9)

            def on(y):
                setattr(self, body, int(math.copysign(1, drive(y))))
                return y
            ev.direction = 1
        else:
            def ev(t, y):
                # The body stops (a velocity of 1e-12 the other way, so that a restart at
                # rest is not taken for a stop).
                return mode * y[v] + 1e-12

            def on(y):
                # It sticks unless the drive beats the friction.
                y[v] = 0.0
                d = drive(y)
                setattr(self, body, 0 if abs(d) <= limit else int(math.copysign(1, d)))
                return y
            ev.direction = -1
        return ev, on

    def events(self, u):
        """Terminal events of the current modes, each with the mode change it makes."""
        evs = []
        if self.tc > 0.0:
            evs.append(self._friction_event("beam", 3, self.tc, lambda y: self.beam_drive(y, u)))
        if self.f > 0.0:
            evs.append(self._friction_event("ball", 1, self.f, self.ball_drive))
        if self.a1 > 0.0:
            if self.play == 0:
                h, a1 = self.held, self.a1

                def ev(t, y, h=h, a1=a1):
                    return abs(y[2] - h) - a1

                def on(y):
                    # The beam takes up the play on one side.
                    self.play = 1 if y[2] > self.held else -1
                    return y
                ev.direction = 1
            else:
                s = self.play

                def ev(t, y, s=s):
                    return s * y[3] + 1e-12

                def on(y):
                    # The beam turns back: the play opens and the ball side holds.
                    self.held = y[2] - self.play * self.a1
                    self.play = 0
                    return y
                ev.direction = -1
            evs.append((ev, on))
        for ev, _ in evs:
            ev.terminal = True
        return evs


def measure(rig, y, rng):
    xs = rig.e.get("ball_sensor", {})
    al = rig.e.get("angle_sensor", {})
    mx = xs.get("scale", 1.0) * y[0] + xs.get("offset", 0.0)
    ma = al.get("scale", 1.0) * y[2]
    mx += rng.normal(0.0, SENSORS["x_noise_std"])
    ma += rng.normal(0.0, SENSORS["alpha_noise_std"])
    qx, qa = SENSORS["x_quantum"], SENSORS["alpha_quantum"]
    return qx * round(mx / qx), qa * round(ma / qa)


def reference(kind, t_end, rng):
    """The set-point at every sample: "square" (0.1 m, period 20 s, as the shared logs),
    "steps" (levels drawn in [-0.15, 0.15] m, each held 4 to 12 s), or "sine" (0.1 m, period
    13 s)."""
    n = int(round(t_end / TS))
    t = np.arange(n + 1) * TS
    if kind == "square":
        return np.where(np.floor(t / 10.0 + 1e-9) % 2 == 0, 0.1, -0.1)
    if kind == "sine":
        return 0.1 * np.sin(2 * np.pi * t / 13.0)
    if kind == "steps":
        out = np.empty(n + 1)
        k = 0
        while k <= n:
            hold = int(round(rng.uniform(4.0, 12.0) / TS))
            out[k:k + hold] = round(rng.uniform(-0.15, 0.15), 3)
            k += hold
        return out
    raise ValueError(f"unknown reference {kind!r} (square, steps, sine)")


def simulate(effects, seed, t_end=120.0, ref="square", rtol=1e-10, atol=1e-12, states=None):
    """The closed loop; returns rows (t, x_ref, tau, x, alpha) at the sample instants. A
    list given as `states` receives the true (x, xd, alpha, ad, ball mode, beam mode) there."""
    rng = np.random.default_rng(seed)
    refs = reference(ref, t_end, np.random.default_rng(seed + 1_000_003))
    rig = Rig(effects)
    delay = effects.get("input_delay", {}).get("delay", 0.0)
    m, g, b = PLANT["m"], PLANT["g"], PLANT["b"]
    y = [0.0, 0.0, 0.0, 0.0, 0.0]
    n = int(round(t_end / TS))
    rows = []
    # Inputs reaching the plant: (time it starts to act, value); 0 before the first.
    pending = []
    u_now = 0.0
    events = 0
    for k in range(n + 1):
        t = k * TS
        x_ref = float(refs[k])
        mx, ma = measure(rig, y, rng)
        s = np.array([mx - x_ref, y[1], ma, y[3]])
        u = float(-K @ s - m * g * x_ref / b)
        rows.append((t, x_ref, u, mx, ma))
        if states is not None:
            states.append((*y[:4], rig.ball, rig.beam))
        if abs(y[0]) > 0.4 or abs(y[2]) > 0.5:
            raise RuntimeError(
                f"the loop lost the ball at t = {t:.2f} s (x = {y[0]:.3f} m, alpha = "
                f"{y[2]:.3f} rad): the beam is 0.8 m long; no log written")
        if k == n:
            break
        pending.append((t + delay, u))
        t_next = (k + 1) * TS
        while t < t_next - 1e-15:
            # The next input switch inside this interval, if any.
            if pending and pending[0][0] <= t + 1e-15:
                u_now = pending.pop(0)[1]
                continue
            t_stop = min(t_next, pending[0][0]) if pending else t_next
            y = rig.settle(y, u_now)
            evs = rig.events(u_now)
            sol = solve_ivp(lambda tt, yy: rig.rhs(tt, yy, u_now), (t, t_stop), y, method="DOP853",
                            events=[e for e, _ in evs], rtol=rtol, atol=atol)
            if sol.status < 0:
                raise RuntimeError(f"integration failed at t = {t}: {sol.message}")
            y = list(sol.y[:, -1])
            t = sol.t[-1]
            if sol.status == 1:
                # An event: its mode change, and a restart from there.
                fired = [i for i, te in enumerate(sol.t_events) if te.size]
                y = evs[fired[0]][1](y)
                events += 1
                if events > 200 * (k + 1):
                    raise RuntimeError(f"more than 200 events per sample by t = {t}")
    return rows


def write(out_dir, effects, seed, t_end, ref="square"):
    os.makedirs(out_dir, exist_ok=True)
    rows = simulate(effects, seed, t_end, ref)
    tmp = os.path.join(out_dir, "log.csv.part")
    with open(tmp, "w") as f:
        f.write("t,x_ref,tau,x,alpha\n")
        for t, r, u, x, a in rows:
            f.write(f"{t:.2f},{r},{u:.9g},{x:.9g},{a:.9g}\n")
    os.replace(tmp, os.path.join(out_dir, "log.csv"))
    with open(os.path.join(out_dir, "log.toml"), "w") as f:
        f.write(MANIFEST.format(**PLANT, **SENSORS))
    with open(os.path.join(out_dir, "truth.json"), "w") as f:
        json.dump({"generator": "independent_log.py", "seed": seed, "reference": ref,
                   "t_end": t_end, "effects": effects}, f,
                  indent=1)
    return os.path.join(out_dir, "log.toml")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out_dir")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--t-end", type=float, default=120.0)
    ap.add_argument("--reference", default="square", choices=["square", "steps", "sine"])
    ap.add_argument("--effect", action="append", default=[], help="kind:key=value,...")
    a = ap.parse_args(argv)
    effects = {}
    for text in a.effect:
        kind, params = parse_effect(text)
        effects[kind] = params
    print(write(a.out_dir, effects, a.seed, a.t_end, a.reference))


if __name__ == "__main__":
    sys.exit(main())
