//! The sampled-data loop: continuous hybrid plant, discrete controller, zero-order hold.
//!
//! At each sample instant `t_k = k Ts` the outputs are measured (sensor effects, noise and
//! quantisation), the controller (or the open-loop input) computes `u_k`, and `u_k` is held.
//! The plant receives it after `input_delay`, i.e. the held value switches at `t_k + delay`:
//! those instants are segment boundaries, so the delay is exact for any value. Between
//! boundaries the integrator advances the rig frozen in its current mode; at a located guard
//! crossing the loop applies the transition and the state reset, records the event, and
//! continues from the event time. The loop only records; the meaning of every event lives in
//! [`crate::rig::Rig`].

use crate::controller::Measurement;
use crate::controller::{reference_samples, LawDrive};
use crate::error::{IntegrationError, Result};
use crate::integrate::{
    Dense, Integrator, IntegratorModel, State, StepStats, StopReason, Workspace,
};
use crate::rig::{GuardKind, ModeSystem, Modes, Rig};
use crate::scenario::Scenario;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::collections::VecDeque;

/// One located event (mode switch).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EventRecord {
    /// Time (s).
    pub t: f64,
    /// Name of the guard or transition.
    pub guard: &'static str,
    /// Mode code before ([`Modes::code`]).
    pub from: u8,
    /// Mode code after.
    pub to: u8,
}

/// Result of a simulation. Signals are indexed (signal, time), as in python-control.
#[derive(Debug, Clone, Default)]
pub struct SimResponse {
    /// Names of the states.
    pub state_names: Vec<&'static str>,
    /// Log times (s), every `log_dt`.
    pub time: Vec<f64>,
    /// States at the log times, one vector per state.
    pub states: Vec<Vec<f64>>,
    /// Controller output held at the log times.
    pub inputs: Vec<f64>,
    /// Input reaching the plant (after delay; before saturation and lag).
    pub applied: Vec<f64>,
    /// Reference of x at the log times.
    pub reference: Vec<f64>,
    /// Angle seen by the ball (rad).
    pub theta: Vec<f64>,
    /// Mode codes ([`Modes::code`]).
    pub modes: Vec<u8>,
    /// Every event in time order.
    pub events: Vec<EventRecord>,
    /// Integrator counters.
    pub stats: StepStats,
    /// State at `t_end`.
    pub final_state: Vec<f64>,
    /// Sample instants (s).
    pub sample_time: Vec<f64>,
    /// Measured positions at the sample instants (one vector per measured position, in the
    /// plant's position order: x, then alpha for he2007).
    pub measured: Vec<Vec<f64>>,
    /// Controller output computed at each sample instant.
    pub commanded: Vec<f64>,
    /// Reference at each sample instant.
    pub sample_reference: Vec<f64>,
    /// Names of the controller's own signals (`Hd`, `Vd` of IDA-PBC, ...).
    pub signal_names: Vec<&'static str>,
    /// The controller's signals at the log times, one vector per name.
    pub signals: Vec<Vec<f64>>,
}

impl SimResponse {
    /// The run as a measured log (FORMATS.md section 5): one row per sample instant with
    /// `t, x_ref, <input>, <measured positions>`, the positions as the sensors read them
    /// (sensor effects, noise, quantisation). `input` names the input column.
    pub fn measured_log_csv(&self, input: &str, positions: &[&str]) -> String {
        use std::fmt::Write as _;
        let mut s = format!("t,x_ref,{input}");
        for p in positions {
            s.push(',');
            s.push_str(p);
        }
        s.push('\n');
        for k in 0..self.sample_time.len() {
            let _ = write!(
                s,
                "{},{},{}",
                self.sample_time[k], self.sample_reference[k], self.commanded[k]
            );
            for m in &self.measured {
                let _ = write!(s, ",{}", m[k]);
            }
            s.push('\n');
        }
        s
    }

    /// A state's log by name.
    pub fn state(&self, name: &str) -> Option<&[f64]> {
        self.state_names
            .iter()
            .position(|n| *n == name)
            .map(|i| self.states[i].as_slice())
    }

    /// A controller law's signal (`Hd`, `z1`, ...) by name.
    pub fn signal(&self, name: &str) -> Option<&[f64]> {
        self.signal_names
            .iter()
            .position(|n| *n == name)
            .map(|i| self.signals[i].as_slice())
    }
}

struct Logger {
    log_dt: f64,
    next: u64,
    nx: usize,
    out: SimResponse,
}

struct RowCtx<'a> {
    sc: &'a Scenario,
    modes: Modes,
    u_cmd: f64,
    u_in: f64,
    r: f64,
    /// A continuous law: the logged input is evaluated on the logged state.
    law: Option<&'a LawDrive<'a>>,
}

impl Logger {
    /// Slack for the rounding of log times against segment ends: 1e-9 s, less for a log
    /// step under 1 us (an absolute slack over a tiny step is an unbounded count of points).
    fn tol(&self) -> f64 {
        1e-9_f64.min(1e-3 * self.log_dt)
    }

    fn next_t(&self) -> f64 {
        self.next as f64 * self.log_dt
    }

    fn push(&mut self, t: f64, x: &State, c: &RowCtx) {
        self.out.time.push(t);
        for i in 0..self.nx {
            self.out.states[i].push(x[i]);
        }
        let (u_cmd, u_in) = match c.law {
            Some(d) => {
                let u = d.u(t, x);
                (u, u)
            }
            None => (c.u_cmd, c.u_in),
        };
        if let Some(law) = c.sc.controller.as_ref().and_then(|m| m.law()) {
            let (vals, n) = law.signals(x);
            for (sig, v) in self.out.signals.iter_mut().zip(&vals[..n]) {
                sig.push(*v);
            }
        }
        self.out.inputs.push(u_cmd);
        self.out.applied.push(u_in);
        self.out.reference.push(c.r);
        self.out.theta.push(c.sc.rig.theta(&c.modes, x, u_in));
        self.out.modes.push(c.modes.code());
        self.next += 1;
    }

    /// Emit the log points of `[ta, tb)` from a step's dense output.
    fn span(&mut self, ta: f64, tb: f64, dense: &Dense, c: &RowCtx) {
        loop {
            let t = self.next_t();
            if t >= tb - self.tol() {
                break;
            }
            let x = dense.eval(t.clamp(ta, tb));
            self.push(t, &x, c);
        }
    }
}

/// Measure the outputs: sensor effects, then noise, then quantisation, on the positions;
/// tachometer rates through the sensor scale.
fn measure(sc: &Scenario, x: &State, rng: &mut Option<ChaCha8Rng>) -> State {
    let e = &sc.rig.effects;
    let s = &sc.sensors;
    let mut y = *x;
    let pairs = sc.rig.plant.position_velocity_pairs();
    for &(p, v) in pairs {
        let role = sc.rig.plant.role_of(p).unwrap_or(crate::plant::Role::Ball);
        let (scale, _) = e.sensor.gain(role);
        let (std, q) = match role {
            crate::plant::Role::Ball => (s.x_noise_std, s.x_quantum),
            crate::plant::Role::Beam => (s.alpha_noise_std, s.alpha_quantum),
        };
        let mut val = e.sensor.measure(role, x[p]);
        if std > 0.0 {
            if let Some(r) = rng.as_mut() {
                // std > 0 was validated, so the distribution exists.
                if let Ok(n) = Normal::new(0.0, std) {
                    val += n.sample(r);
                }
            }
        }
        if q > 0.0 {
            val = q * (val / q).round();
        }
        y[p] = val;
        y[v] = scale * x[v];
    }
    y
}

/// Mutable state of the loop carried across sample intervals.
pub(crate) struct IntervalState<'a> {
    pub x: &'a mut State,
    pub modes: &'a mut Modes,
    /// Input currently reaching the plant (after the delay).
    pub u_in: &'a mut f64,
    /// Pending delayed inputs `(switch time, value)`, in time order.
    pub queue: &'a mut VecDeque<(f64, f64)>,
    pub ws: &'a mut Workspace,
    pub stats: &'a mut StepStats,
}

/// Advance the rig over one sample interval `[tk, tk1)`: apply the delayed input switches
/// that fall due, refresh the modes, integrate between boundaries, and handle every located
/// event. `observe(ta, tb, dense, modes, u_in)` sees every accepted piece of solution. With
/// `law`, the input is the law evaluated on the state (a continuous-time controller) and
/// `u_in` is not used.
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_interval<O, E>(
    rig: &Rig,
    integrator: &IntegratorModel,
    st: IntervalState,
    law: Option<&LawDrive>,
    tk: f64,
    tk1: f64,
    max_events: usize,
    observe: &mut O,
    on_event: &mut E,
) -> Result<()>
where
    O: FnMut(f64, f64, &Dense, Modes, f64),
    E: FnMut(EventRecord),
{
    let IntervalState {
        x,
        modes,
        u_in,
        queue,
        ws,
        stats,
    } = st;
    let mut t = tk;
    let mut n_events = 0usize;
    loop {
        while let Some(&(ts_switch, u)) = queue.front() {
            if ts_switch <= t + 1e-12 {
                *u_in = u;
                queue.pop_front();
            } else {
                break;
            }
        }
        let u_here = law.map_or(*u_in, |d| d.u(t, x));
        rig.refresh(modes, x, u_here, &mut |name, from, to| {
            on_event(EventRecord {
                t,
                guard: name,
                from: from.code(),
                to: to.code(),
            });
            n_events += 1;
            stats.events += 1;
        });
        let t_stop = match queue.front() {
            Some(&(tsw, _)) if tsw < tk1 => tsw,
            _ => tk1,
        };
        // A settled actuator lag: the segment stops where the lag's decay has fallen below
        // the double's resolution (see `lag_settle_time`), and the lag state is set there.
        let t_settle = match law {
            None => lag_settle_time(rig, x, *u_in, t),
            Some(_) => None,
        };
        if t_settle.is_some_and(|ts| ts <= t) {
            settle_lag(rig, x, *u_in);
        }
        let settle = t_settle.filter(|&ts| ts > t && ts < t_stop);
        let t_stop = settle.unwrap_or(t_stop);
        let (m_now, u_now) = (*modes, *u_in);
        let mut obs = |ta: f64, tb: f64, d: &Dense| observe(ta, tb, d, m_now, u_now);
        let (seg, kind_of) = match law {
            None => {
                let sys = ModeSystem::new(rig, *modes, *u_in);
                let seg = integrator.advance(&sys, t, *x, t_stop, ws, stats, &mut obs)?;
                let kind = match seg.reason {
                    StopReason::Guard { index } => Some(sys.kind(index)),
                    StopReason::Reached => None,
                };
                (seg, kind)
            }
            Some(d) => {
                let sys = ModeSystem::with_drive(rig, *modes, *d);
                let seg = integrator.advance(&sys, t, *x, t_stop, ws, stats, &mut obs)?;
                let kind = match seg.reason {
                    StopReason::Guard { index } => Some(sys.kind(index)),
                    StopReason::Reached => None,
                };
                (seg, kind)
            }
        };
        t = seg.t;
        *x = seg.x;
        match kind_of {
            None => {
                if settle.is_some() {
                    settle_lag(rig, x, *u_in);
                } else if t_stop >= tk1 {
                    return Ok(());
                }
            }
            Some(kind) => {
                if kind == GuardKind::ControllerDomain {
                    if let Some(d) = law {
                        return Err(d.law.domain_error(t, x).into());
                    }
                }
                let from = *modes;
                let u_here = law.map_or(*u_in, |d| d.u(t, x));
                rig.on_guard(kind, t, modes, x, u_here)?;
                on_event(EventRecord {
                    t,
                    guard: kind.name(),
                    from: from.code(),
                    to: modes.code(),
                });
                stats.events += 1;
                n_events += 1;
                if n_events > max_events {
                    return Err(IntegrationError::EventChattering {
                        t,
                        t_sample_end: tk1,
                        guard: kind.name().to_string(),
                        max: max_events,
                    }
                    .into());
                }
            }
        }
    }
}

/// Relative size below which an actuator lag's remaining decay is dropped: that of the
/// double's resolution, far below any integrator tolerance.
const LAG_SETTLED: f64 = 1e-14;

/// When the actuator lag, driven from `x` at `t` by the held input `u_in`, has decayed to
/// within [`LAG_SETTLED`] of the input: `t + tau ln(|d| / eps)` for the deviation `d`
/// (the lag's exact solution under a held input); `Some(t)` when it already has, `None`
/// without a lag. A lag much shorter than a segment is otherwise stiff for an explicit
/// integrator to its end (steps of a few tau): from this time on, its state equals the
/// input exactly, its rate is exactly 0, and the steps are free to grow.
fn lag_settle_time(rig: &Rig, x: &State, u_in: f64, t: f64) -> Option<f64> {
    let (tau, i) = (rig.effects.actuator_lag?, rig.lag_index()?);
    let u = crate::effects::input::saturate(&rig.effects, u_in);
    let d = (x[i] - u).abs();
    if d == 0.0 {
        return None;
    }
    let eps = LAG_SETTLED * u.abs().max(x[i].abs());
    if d <= eps {
        return Some(t);
    }
    Some(t + tau * (d / eps).ln())
}

/// Set a settled lag's state to its input (see [`lag_settle_time`]).
fn settle_lag(rig: &Rig, x: &mut State, u_in: f64) {
    if let Some(i) = rig.lag_index() {
        x[i] = crate::effects::input::saturate(&rig.effects, u_in);
    }
}

/// Simulate a scenario from `t = 0` to `sim.t_end`.
pub fn simulate(sc: &Scenario) -> Result<SimResponse> {
    simulate_with(sc, &mut |_| true)
}

/// [`simulate`], calling `on_sample(t)` at every controller sample instant `t` before the
/// interval from it is integrated (for a progress display); a `false` from it stops the run
/// with [`crate::Error::Interrupted`]. The hook sees the time only: the run's numbers do not
/// depend on it.
pub fn simulate_with(sc: &Scenario, on_sample: &mut dyn FnMut(f64) -> bool) -> Result<SimResponse> {
    let rig = &sc.rig;
    let nx = rig.nx();
    let ts = sc.sample_time;
    let opts = &sc.sim;
    let t_end = opts.t_end;
    let delay = rig.effects.input_delay;
    let mut controller = sc.controller.clone();
    if let Some(c) = controller.as_mut() {
        c.reset();
    }
    let mut rng = if sc.sensors.x_noise_std > 0.0 || sc.sensors.alpha_noise_std > 0.0 {
        Some(ChaCha8Rng::seed_from_u64(sc.sensors.seed))
    } else {
        None
    };

    let mut x = sc.initial;
    let cont_law = sc.controller.as_ref().and_then(|c| c.continuous_law());
    if let Some(law) = cont_law {
        if law.has_domain() && law.domain(&x) >= 0.0 {
            return Err(law.domain_error(0.0, &x).into());
        }
    }
    // Input at the plant before the first delayed command arrives.
    let mut u_in = match cont_law {
        Some(law) => law.u(&x, &reference_samples(&sc.reference, 0.0)),
        None => 0.0,
    };
    let mut modes = rig.initial_modes(&x, u_in);
    let npairs = rig.plant.position_velocity_pairs().len();
    // Every log vector is allocated once at its final size.
    let n_log = (t_end / opts.log_dt + 1e-9).floor() as usize + 1;
    let n_smp = ((t_end / ts) - 1e-9).ceil().max(1.0) as usize;
    let v_log = || Vec::with_capacity(n_log);
    let v_smp = || Vec::with_capacity(n_smp);
    let law_names = sc
        .controller
        .as_ref()
        .and_then(|c| c.law())
        .map_or_else(Vec::new, |l| l.signal_names().to_vec());
    let mut log = Logger {
        log_dt: opts.log_dt,
        next: 0,
        nx,
        out: SimResponse {
            state_names: rig.state_names(),
            time: v_log(),
            states: (0..nx).map(|_| v_log()).collect(),
            inputs: v_log(),
            applied: v_log(),
            reference: v_log(),
            theta: v_log(),
            modes: Vec::with_capacity(n_log),
            sample_time: v_smp(),
            measured: (0..npairs).map(|_| v_smp()).collect(),
            commanded: v_smp(),
            sample_reference: v_smp(),
            signals: law_names.iter().map(|_| v_log()).collect(),
            signal_names: law_names,
            ..SimResponse::default()
        },
    };
    let mut stats = StepStats::with_budget(opts.max_steps);
    let mut ws = Workspace::default();
    let mut queue: VecDeque<(f64, f64)> = VecDeque::new();
    let mut events: Vec<EventRecord> = Vec::new();
    let n_samples = ((t_end / ts) - 1e-9).ceil().max(1.0) as u64;

    for k in 0..n_samples {
        let tk = k as f64 * ts;
        let tk1 = ((k + 1) as f64 * ts).min(t_end);
        if !on_sample(tk) {
            return Err(crate::Error::Interrupted);
        }
        let rs = reference_samples(&sc.reference, tk);
        let r = rs[0];
        let y = measure(sc, &x, &mut rng);
        let u_cmd = match (controller.as_mut(), &sc.input) {
            (Some(c), _) => c.output(tk, &Measurement { y, truth: x }, &rs),
            (None, Some(sig)) => sig.value(tk),
            (None, None) => 0.0,
        };
        let drive = cont_law.map(|law| LawDrive {
            law,
            reference: &sc.reference,
            held: rs,
        });
        log.out.sample_time.push(tk);
        for (j, &(p, _)) in rig.plant.position_velocity_pairs().iter().enumerate() {
            log.out.measured[j].push(y[p]);
        }
        log.out.commanded.push(u_cmd);
        log.out.sample_reference.push(r);
        queue.push_back((tk + delay, u_cmd));

        run_interval(
            rig,
            &opts.integrator,
            IntervalState {
                x: &mut x,
                modes: &mut modes,
                u_in: &mut u_in,
                queue: &mut queue,
                ws: &mut ws,
                stats: &mut stats,
            },
            drive.as_ref(),
            tk,
            tk1,
            opts.max_events_per_sample,
            &mut |ta, tb, d, m, u| {
                log.span(
                    ta,
                    tb,
                    d,
                    &RowCtx {
                        sc,
                        modes: m,
                        u_cmd,
                        u_in: u,
                        r,
                        law: drive.as_ref(),
                    },
                )
            },
            &mut |e| events.push(e),
        )?;
    }
    // The log point at t_end, if it lies on the log grid.
    let end_drive = cont_law.map(|law| LawDrive {
        law,
        reference: &sc.reference,
        held: reference_samples(&sc.reference, t_end),
    });
    let ctx = RowCtx {
        sc,
        modes,
        u_cmd: log.out.commanded.last().copied().unwrap_or(0.0),
        u_in,
        r: sc.reference.value(t_end),
        law: end_drive.as_ref(),
    };
    while log.next_t() <= t_end + log.tol() {
        let t = log.next_t();
        log.push(t, &x, &ctx);
    }
    let mut out = log.out;
    out.events = events;
    out.stats = stats;
    out.final_state = x.iter().take(nx).copied().collect();
    Ok(out)
}
