import os
"""Writes presets/{quick,paper}/*.toml. Run from anywhere: python3 presets/generate.py"""
root = os.path.dirname(os.path.abspath(__file__))
SCHED = ["linear_full", "linear_half", "linear_quarter", "one_zero"]

def methods_full(lam=10.0):
    m = [dict(kind="plato", **{"lambda": lam}), dict(kind="supervised")]
    m += [dict(kind="dagger", schedule=s) for s in SCHED]
    m += [dict(kind="coaching", schedule=s, **{"lambda": lam}) for s in SCHED]
    return m

def methods_quick(lam=10.0):
    return [dict(kind="plato", **{"lambda": lam}), dict(kind="supervised"),
            dict(kind="dagger", schedule="one_zero"),
            dict(kind="coaching", schedule="one_zero", **{"lambda": lam})]

def fmt(v):
    if isinstance(v, bool): return "true" if v else "false"
    if isinstance(v, float): return repr(v)
    if isinstance(v, int): return str(v)
    return '"%s"' % v

def write(name, scale, world, sensor, desc, methods, iterations, flight, seeds, flights, cap,
          commands=False, observation=None, trainer=None, sensor_noise=None, header=None):
    sn = sensor_noise if sensor_noise is not None else (0.05 if sensor == "laser" else 0.01)
    out = "results/%s" % name if scale == "quick" else "results/%s_paper" % name
    L = []
    L.append("# %s (%s scale)" % (name, scale))
    if header: L.append("# " + header)
    L.append("# Generated layout; edit freely. Schema: see the plato-experiments crate docs.")
    L.append('name = "%s"' % (name if scale == "quick" else name + "_paper"))
    if scale == "quick":
        desc = desc.replace(" (4 schedules each)", "").replace("Paper ", "Quick version of paper ")
    L.append('description = "%s"' % desc)
    L.append('output = "%s"' % out)
    L.append('world = "%s"' % world)
    L.append('sensor = "%s"' % sensor)
    if observation: L.append('observation = "%s"' % observation)
    if commands: L.append("commands = true")
    L.append("iterations = %d" % iterations)
    L.append("flight_time_s = %s" % fmt(float(flight)))
    L.append("seeds = { count = %d, base = 0 }" % seeds)
    L.append("")
    L.append("[evaluation]")
    L.append("flights = %d" % flights)
    L.append("max_flight_time_s = %s" % fmt(float(cap)))
    L.append("")
    L.append("[noise]")
    L.append("control_rad_s = 5.0")
    L.append("orientation = 0.01")
    L.append("linear_velocity_m_s = 0.05")
    L.append("angular_velocity_rad_s = 0.05")
    L.append("sensor = %s" % fmt(sn))
    for m in methods:
        L.append("")
        L.append("[[methods]]")
        for k in ["kind", "lambda", "schedule", "conditions", "observation", "label"]:
            if k in m: L.append("%s = %s" % (k, fmt(m[k])))
    if trainer:
        for table, kv in trainer:
            L.append("")
            L.append("[%s]" % table)
            for k, v in kv: L.append("%s = %s" % (k, fmt(v)))
    os.makedirs(os.path.join(root, scale), exist_ok=True)
    open(os.path.join(root, scale, name + ".toml"), "w").write("\n".join(L) + "\n")

Q = dict(iterations=4, flight=20, seeds=2, flights=6, cap=20)
P = dict(iterations=10, flight=120, seeds=10, flights=20, cap=60)

exps = [
  ("canyon_laser", "canyon", "laser", "Paper Fig. 3a: winding canyon, 30-beam laser; PLATO vs supervised, DAgger and coaching (4 schedules each).", {}),
  ("canyon_camera", "canyon", "camera", "Paper Fig. 3b: winding canyon, 5x20 camera; PLATO vs supervised, DAgger and coaching (4 schedules each).", {}),
  ("forest_laser", "forest", "laser", "Paper Fig. 3d: forest, 30-beam laser; PLATO vs supervised, DAgger and coaching (4 schedules each).", {}),
  ("forest_camera", "forest", "camera", "Paper Fig. 3e: forest, 5x20 camera; PLATO vs supervised, DAgger and coaching (4 schedules each).", {}),
  ("forest_laser_commands", "forest", "laser", "Paper Fig. 3f: forest, laser, user velocity commands (forward 1-2.5 m/s, sideways +-1 m/s) as an extra policy input.", dict(commands=True)),
]
for name, world, sensor, desc, kw in exps:
    qm = methods_quick()
    if name == "forest_camera":
        # lambda = 20: scan of PLATO lambda in {10, 20, 30, 50} on this preset (docs/RESULTS.md).
        qm = [dict(kind="plato", **{"lambda": 20.0}), dict(kind="dagger", schedule="one_zero"), dict(kind="supervised")]
        write(name, "quick", world, sensor, desc.replace("supervised, DAgger and coaching (4 schedules each)", "DAgger (1-0) vs supervised learning"), qm,
              iterations=5, flight=30, seeds=4, flights=8, cap=30, header="The main example (examples/forest_camera.rs): sized to finish in about a minute on 2 cores.")
    else:
        write(name, "quick", world, sensor, desc, qm, **Q, **kw)
    write(name, "paper", world, sensor, desc, methods_full(20.0 if name == "forest_camera" else 10.0), **P, **kw)

# Switching: canyon for the first half of training, then forest, then canyon again.
sw_desc = "Paper Fig. 3c: canyon, then forest, then canyon in one reset-free training flight (5x20 camera). Evaluation flights start at the track's start (in the first canyon section)."
write("switching_camera", "quick", "switching", "camera", sw_desc, methods_quick(), **Q,
      trainer=[("trainer.world.Switching", [("canyon_length", 80.0), ("forest_length", 40.0)])])
write("switching_camera", "paper", "switching", "camera", sw_desc, methods_full(), **P,
      trainer=[("trainer.world.Switching", [("canyon_length", 1200.0), ("forest_length", 720.0)])])

lam_desc = "Paper Fig. 4: sensitivity of PLATO to the KL weight lambda (forest, camera)."
write("lambda_sensitivity", "quick", "forest", "camera", lam_desc,
      [dict(kind="plato", **{"lambda": l}) for l in [1.0, 10.0, 100.0]], **Q)
write("lambda_sensitivity", "paper", "forest", "camera", lam_desc,
      [dict(kind="plato", **{"lambda": l}) for l in [1.0, 3.0, 10.0, 30.0, 100.0]], **P)

fs_desc = "Paper Fig. 5a: PLATO with the observation (laser) policy vs a full-state policy (state + oracle local 2-D distance map), forest."
fs_m = [dict(kind="plato", **{"lambda": 10.0}), dict(kind="plato", **{"lambda": 10.0}, observation="full_state")]
write("full_state_vs_observation", "quick", "forest", "laser", fs_desc, fs_m, **Q)
write("full_state_vs_observation", "paper", "forest", "laser", fs_desc, fs_m, **P)

gps_desc = "Paper Fig. 5b: PLATO (reset-free) vs MPC-GPS (episodic, deterministic resets to fixed start conditions), forest, laser."
write("mpc_gps_forest", "quick", "forest", "laser", gps_desc,
      [dict(kind="plato", **{"lambda": 10.0}), dict(kind="mpc_gps", **{"lambda": 10.0}, conditions=2)], **Q)
write("mpc_gps_forest", "paper", "forest", "laser", gps_desc,
      [dict(kind="plato", **{"lambda": 10.0}), dict(kind="mpc_gps", **{"lambda": 10.0}, conditions=4)], **P)
