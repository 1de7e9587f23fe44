"""Times crocoddyl's FDDP on its quadrotor example the way benches/ilqg.rs
times plato-ilqg, for a side-by-side comparison in one session.

The problem is crocoddyl's own `examples/quadrotor_fwddyn.py` (the Hector
quadrotor: free-flyer base, 4 thrusters on 0.1525 m arms, T = 33 knots,
dt = 0.03 s, Euler integration, goal pose (1, 0, 1) m), built here with
the same models and weights. Measured, like the Rust benches:

* `iteration`: one FDDP iteration (calcDiff, backward pass, line search),
  the mean over the iterations of cold solves: (cold solve - the same call
  with maxiter = 0) / iterations, so the Python-to-C++ conversion of the
  initial guess is not counted;
* `cold_solve`: a full solve from the quasi-static (hover) controls, the
  initial guess of the Rust bench, including that conversion;
* `warm_step` / `warm_step_1iter`: a receding-horizon step in closed loop:
  the previous plan shifted by one knot (last knot repeated) as the warm
  start, the measured state as x0, a solve with a budget of 2 or 1
  iterations; the vehicle then flies the first control (through crocoddyl's
  own model, so the measured state is the predicted one); every 40 steps,
  untimed, it is put back at the start with a cold re-plan. Only the
  `solve` call is timed; `call_overhead` is the same call with maxiter = 0
  (argument conversion and setCandidate), included in the warm-step figures.

Each figure is the median over `--samples` samples of the mean over a batch
of calls sized to about `--sample-ms` milliseconds (criterion-like), with
`--warmup-s` seconds of warm-up. Single-threaded (OMP_NUM_THREADS=1,
problem.nthreads = 1).

    OMP_NUM_THREADS=1 python3 benches/crocoddyl/quadrotor_timing.py
"""

import argparse
import os
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import example_robot_data  # noqa: E402
import numpy as np  # noqa: E402
import pinocchio  # noqa: E402

import crocoddyl  # noqa: E402

T = 33
DT = 3e-2


def build():
    """The shooting problem of crocoddyl's quadrotor_fwddyn.py example."""
    hector = example_robot_data.load("hector")
    model = hector.model
    state = crocoddyl.StateMultibody(model)
    d_cog, cf, cm = 0.1525, 6.6e-5, 1e-6
    placements = [
        (np.array([d_cog, 0, 0]), crocoddyl.ThrusterType.CCW),
        (np.array([0, d_cog, 0]), crocoddyl.ThrusterType.CW),
        (np.array([-d_cog, 0, 0]), crocoddyl.ThrusterType.CCW),
        (np.array([0, -d_cog, 0]), crocoddyl.ThrusterType.CW),
    ]
    thrusters = [
        crocoddyl.Thruster(pinocchio.SE3(np.eye(3), p), cm / cf, kind)
        for p, kind in placements
    ]
    actuation = crocoddyl.ActuationModelFloatingBaseThrusters(state, thrusters)
    nu = actuation.nu
    running = crocoddyl.CostModelSum(state, nu)
    terminal = crocoddyl.CostModelSum(state, nu)
    x_activation = crocoddyl.ActivationModelWeightedQuad(
        np.array([0.1] * 3 + [1000.0] * 3 + [1000.0] * model.nv)
    )
    x_reg = crocoddyl.CostModelResidual(
        state, x_activation, crocoddyl.ResidualModelState(state, state.zero(), nu)
    )
    u_reg = crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelControl(state, nu))
    goal = crocoddyl.CostModelResidual(
        state,
        crocoddyl.ResidualModelFramePlacement(
            state,
            model.getFrameId("base_link"),
            pinocchio.SE3(np.eye(3), np.array([1.0, 0.0, 1.0])),
            nu,
        ),
    )
    running.addCost("xReg", x_reg, 1e-6)
    running.addCost("uReg", u_reg, 1e-6)
    running.addCost("trackPose", goal, 1e-2)
    terminal.addCost("goalPose", goal, 3.0)

    def integrated(costs):
        return crocoddyl.IntegratedActionModelEuler(
            crocoddyl.DifferentialActionModelFreeFwdDynamics(state, actuation, costs), DT
        )

    running_model, terminal_model = integrated(running), integrated(terminal)
    x0 = np.concatenate([hector.q0, np.zeros(model.nv)])
    problem = crocoddyl.ShootingProblem(x0, [running_model] * T, terminal_model)
    problem.nthreads = 1
    return problem, running_model, x0


class Counter(crocoddyl.CallbackAbstract):
    """Counts the iterations of a solve (used in untimed runs only)."""

    def __init__(self):
        crocoddyl.CallbackAbstract.__init__(self)
        self.iterations = 0

    def __call__(self, solver):
        self.iterations += 1


def measure(call, warmup_s, samples, sample_ms):
    """Median and min over `samples` of the mean time of a batch of calls
    (seconds per call); `call()` returns the seconds to count for one call."""
    start = time.perf_counter()
    n = 0
    spent = 0.0
    while time.perf_counter() - start < warmup_s or n < 3:
        spent += call()
        n += 1
    batch = max(1, int(sample_ms * 1e-3 / (spent / n)))
    means = []
    for _ in range(samples):
        means.append(sum(call() for _ in range(batch)) / batch)
    return statistics.median(means), min(means)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=50)
    parser.add_argument("--sample-ms", type=float, default=100.0)
    parser.add_argument("--warmup-s", type=float, default=2.0)
    args = parser.parse_args()
    problem, running_model, x0 = build()
    solver = crocoddyl.SolverFDDP(problem)
    hover = list(problem.quasiStatic([x0] * T))
    xs_init = [x0.copy() for _ in range(T + 1)]

    counter = Counter()
    solver.setCallbacks([counter])
    solver.solve(xs_init, hover, 1000, False)
    iterations = counter.iterations
    print(
        f"crocoddyl {crocoddyl.__version__}, pinocchio {pinocchio.__version__}: "
        f"cold solve {iterations} iterations, cost {solver.cost:.6g}, "
        f"nthreads {problem.nthreads}"
    )
    solver.setCallbacks([])

    def timed(f):
        t = time.perf_counter()
        f()
        return time.perf_counter() - t

    def cold():
        problem.x0 = x0
        return timed(lambda: solver.solve(xs_init, hover, 1000, False))

    def zero():
        problem.x0 = x0
        return timed(lambda: solver.solve(xs_init, hover, 0, False))

    results = {}
    w, s, ms = args.warmup_s, args.samples, args.sample_ms
    results["cold_solve"] = measure(cold, w, s, ms)
    results["call_overhead"] = measure(zero, w, s, ms)
    results["iteration"] = tuple(
        (c - z) / iterations for c, z in zip(results["cold_solve"], results["call_overhead"])
    )

    data = running_model.createData()

    def simulate(x, u):
        running_model.calc(data, x, u)
        return data.xnext.copy()

    for name, budget in [("warm_step", 2), ("warm_step_1iter", 1)]:
        loop = {"k": 0, "x": x0, "iterations": 0, "steps": 0}

        def step():
            if loop["k"] % 40 == 0:
                problem.x0 = x0
                solver.solve(xs_init, hover, 100, False)
                loop["x"] = simulate(x0, solver.us[0])
            loop["k"] += 1
            xs = list(solver.xs[1:]) + [solver.xs[-1]]
            us = list(solver.us[1:]) + [solver.us[-1]]
            xs[0] = loop["x"]
            problem.x0 = loop["x"]
            t = time.perf_counter()
            solver.solve(xs, us, budget, False)
            spent = time.perf_counter() - t
            loop["x"] = simulate(loop["x"], solver.us[0])
            loop["steps"] += 1
            return spent

        results[name] = measure(step, w, s, ms)

    print(f"{'bench':<18} {'median':>10} {'min':>10}")
    for name, (median, best) in results.items():
        print(f"{name:<18} {median * 1e6:>8.1f} us {best * 1e6:>8.1f} us")


if __name__ == "__main__":
    main()
