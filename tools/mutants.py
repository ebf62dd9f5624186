"""The faults ``tools/mutate.py`` applies, one at a time: (id, file, old, new, tests).

Each is a small, plausible fault in a module that carries the physics or a promise;
``old`` must occur exactly once in ``file``. ``tests`` are the test files the harness
runs for it (the suite's files that exercise that module), stopping at the first failure.
"""

T_FRIC = "tests/test_friction_controllers.py"
T_ENG = "tests/test_engine.py"
T_SIM = "tests/test_simulation.py"
T_MET = "tests/test_metrics.py"
T_DYN = "tests/test_dynamics.py"
T_KIN = "tests/test_kinematics.py"
T_TRAJ = "tests/test_trajectory.py"
T_IO = "tests/test_io.py tests/test_hostile.py"
T_GAIN = "tests/test_gain_design.py tests/test_stability.py"
T_VER = "tests/test_verdicts.py"
T_ACT = "tests/test_actuators.py"
T_PUB = "tests/test_published.py"
T_REP = "tests/test_report.py"
T_NOM = "tests/test_nominal.py tests/test_pd_gravity_ff.py"
T_THE = "tests/test_thesis.py"
T_VIZ = "tests/test_viz.py"
T_PROC = "tests/test_processes.py"
T_CHAIN = "tests/test_chain.py"

MUTANTS = [
    # control laws and gains
    ("ct-kd-zeta", "scara_pin/control/gains.py", "kd=np.full(n, 2 * damping * w)",
     "kd=np.full(n, damping * w)", f"{T_GAIN} {T_ENG}"),
    ("pd-kd-sign", "scara_pin/control/pd.py", "return kp * e + kd * de, kp, kd",
     "return kp * e - kd * de, kp, kd", f"{T_FRIC} {T_ENG}"),
    ("smc-layer", "scara_pin/control/pd_smc.py", "sat = min(max(z, -1.0), 1.0)",
     "sat = min(max(z, -2.0), 2.0)", f"{T_FRIC} {T_ENG}"),
    ("smc-lambda", "scara_pin/control/pd_smc.py", "z = (de + G[3 * n + j] * e) * G[6 * n + j]",
     "z = (de + G[3 * n + j] * de) * G[6 * n + j]", f"{T_FRIC} {T_ENG}"),
    ("apd-sigma", "scara_pin/control/apd_smc.py", "    out[6] = sigma\n", "    out[6] = 0.0\n",
     f"{T_FRIC} {T_ENG}"),
    ("apd-x-sign", "scara_pin/control/apd_smc.py", "out[0] = u + x", "out[0] = u - x",
     f"{T_FRIC} {T_ENG}"),
    ("pack-phi", "scara_pin/control/law.py", "1.0 / g.phi, g.sigma))", "g.phi, g.sigma))",
     f"{T_FRIC} {T_ENG}"),
    ("ff-sign", "scara_pin/control/pd_gravity_ff.py", "stateless(out, u + f, due, dude)",
     "stateless(out, u - f, due, dude)", f"{T_NOM}"),
    ("gains-neg", "scara_pin/control/gains.py", "if np.any(a < 0):", "if k == \"phi\" and np.any(a <= 0):",
     f"{T_FRIC} tests/test_hostile.py"),
    # friction
    ("fric-fs-unscaled", "scara_pin/dynamics/friction.py", "self.fc * factor, self.fs * factor, self.ft",
     "self.fc * factor, self.fs, self.ft", f"{T_FRIC} tests/test_sweep.py"),
    ("fric-sign", "scara_pin/dynamics/friction.py", "kc = p.factor * (-1.0 if self.model == \"published\" else 1.0)",
     "kc = p.factor * (1.0 if self.model == \"published\" else -1.0)", f"{T_FRIC}"),
    ("fric-stribeck-exp", "scara_pin/dynamics/friction.py", "ex = math.exp(-(x * x))", "ex = math.exp(-x)",
     f"{T_FRIC}"),
    ("fric-viscous", "scara_pin/dynamics/friction.py", "f = kcg * sig + kb * v", "f = kcg * sig - kb * v",
     f"{T_FRIC}"),
    ("fric-factor", "scara_pin/dynamics/friction.py", "np.array([float(self.model != \"none\"), kc, p.fc, p.fs, p.ft, p.factor * p.b,",
     "np.array([float(self.model != \"none\"), kc, p.fc, p.fs, p.ft, p.b,", f"{T_FRIC}"),
    # trajectory
    ("quintic-s", "scara_pin/motion/trajectory.py", "s = tau**3 * (10 - 15 * tau + 6 * tau**2)",
     "s = tau**3 * (10 - 15 * tau + 5 * tau**2)", f"{T_TRAJ}"),
    ("quintic-dds", "scara_pin/motion/trajectory.py", "dds = 60 * tau * (1 - tau) * (1 - 2 * tau) / T**2",
     "dds = 60 * tau * (1 - tau) * (1 - 2 * tau) / T", f"{T_TRAJ}"),
    ("joint-q-start-check", "scara_pin/motion/trajectory.py",
     'for label, q in (("q_start", traj.q_start), ("q_end", traj.q_end)):',
     'for label, q in (("q_end", traj.q_end),):', f"{T_TRAJ} {T_ENG}"),
    ("circle-d2", "scara_pin/motion/trajectory.py", "d2[:, b] = -((2 * np.pi) ** 2) * R * np.sin(w)",
     "d2[:, b] = -(2 * np.pi) * R * np.sin(w)", f"{T_TRAJ}"),
    ("held-jump", "scara_pin/motion/trajectory.py", "j = np.floor(x + JUMP_TOLERANCE).astype(int) - 1",
     "j = np.floor(x + JUMP_TOLERANCE).astype(int)", f"{T_TRAJ} {T_SIM}"),
    # metrics
    ("rms-is-max", "scara_pin/core/error_stats.py", '"rms": np.sqrt((err**2).mean(axis=0)),',
     '"rms": np.abs(err).max(axis=0),', f"{T_MET}"),
    ("sd-ddof", "scara_pin/core/error_stats.py", '"sd": err.std(axis=0, ddof=1),', '"sd": err.std(axis=0),',
     f"{T_MET}"),
    ("chatter-per-T", "scara_pin/metrics/tracking.py", "return np.abs(np.diff(ubar, axis=0)).sum(axis=0) / T",
     "return np.abs(np.diff(ubar, axis=0)).sum(axis=0)", f"{T_MET}"),
    ("peak-signed", "scara_pin/metrics/tracking.py", '"peak_abs": np.abs(u).max(axis=0),',
     '"peak_abs": u.max(axis=0),', f"{T_MET}"),
    ("task-rms-sum", "scara_pin/core/error_stats.py", "return float(np.sqrt((err**2).sum(axis=1).mean()))",
     "return float(np.sqrt((err**2).mean()))", f"{T_MET}"),
    ("polyline-last-segment", "scara_pin/metrics/tracking.py",
     "for a in range(b * _LEAF, min((b + 1) * _LEAF, m)):\n                    d2",
     "for a in range(b * _LEAF, min((b + 1) * _LEAF, m - 1)):\n                    d2", T_MET),
    ("polyline-prune", "scara_pin/metrics/tracking.py", "            if d2 >= best:\n                continue",
     "            if d2 >= 0.25 * best:\n                continue", T_MET),
    ("miss-tol", "scara_pin/metrics/tracking.py", "MISS_TOLERANCE = {\"rad\": 0.1, \"m\": 0.01}",
     "MISS_TOLERANCE = {\"rad\": 0.1, \"m\": 0.1}", f"{T_MET}"),
    # dynamics and kinematics
    ("dyn-finite", "scara_pin/dynamics/terms.py", "            and _isfinite(sum(q.tolist()))):\n        return _crba",
     "            ):\n        return _crba", f"{T_DYN} tests/test_hostile.py"),
    ("ik-l1-l3", "scara_pin/model/kinematics.py", "c = (pts[:, 0] ** 2 + pts[:, 1] ** 2 - L1**2 - L3**2) / (2 * L1 * L3)",
     "c = (pts[:, 0] ** 2 + pts[:, 1] ** 2 - L1**2 - L1**2) / (2 * L1 * L3)", f"{T_KIN}"),
    # the engine
    ("ros2-weights", "scara_pin/engine/kernels.py", "h * (1.5 * S[k1 + j] + 0.5 * S[kst + j])",
     "h * (1.0 * S[k1 + j] + 0.5 * S[kst + j])", f"{T_ENG} {T_SIM}"),
    ("rk4-table", "scara_pin/engine/kernels.py", "RK4_STAGES = ((0, 0, 0), (1, 0, 1), (1, 0, 1), (1, 1, 2))",
     "RK4_STAGES = ((0, 0, 0), (1, 0, 1), (1, 1, 1), (1, 1, 2))", f"{T_ENG} {T_SIM}"),
    ("rk4-half", "scara_pin/engine/kernels.py", "scale = 0.5 * h if stage < 2 else h",
     "scale = 0.5 * h if stage < 1 else h", f"{T_ENG} {T_SIM}"),
    ("gamma", "scara_pin/engine/integrators.py", "GAMMA = 1.0 + 1.0 / math.sqrt(2.0)",
     "GAMMA = 1.0 - 1.0 / math.sqrt(2.0)", f"{T_ENG} {T_SIM}"),
    ("noise-last", "scara_pin/engine/kernels.py", "k = min(k, int(S[NOISE_LAST]))", "k = 0",
     f"{T_ENG} {T_SIM}"),
    ("divergence", "scara_pin/engine/fixed_step.py", "DIVERGENCE_LIMIT = 1e8", "DIVERGENCE_LIMIT = 1e300",
     f"{T_ENG} {T_SIM} tests/test_hostile.py"),
    ("model-v", "scara_pin/engine/kernels.py", "        if S[MODEL] == 2.0:\n            S[_o(n, _VM) + j]",
     "        if S[MODEL] >= 1.0:\n            S[_o(n, _VM) + j]", f"{T_NOM} {T_ENG}"),
    ("spec-gain-negative", "scara_pin/sim/spec.py",
     'out.append((k, _number(v, f"{name}.{k}", low=0.0, positive=not allow_zero)))',
     'out.append((k, _number(v, f"{name}.{k}", low=-1e9, positive=False)))',
     "tests/test_hostile.py tests/test_sweep.py"),
    ("quarter-step", "scara_pin/report/build.py", "dt = Tc / math.ceil(Tc / dt - 1e-9)", "dt = dt",
     f"{T_REP}"),
    # outputs
    ("io-fsync", "scara_pin/core/io.py", "            os.fsync(fh.fileno())\n", "", f"{T_IO}"),
    ("io-recheck", "scara_pin/core/io.py",
     "        out = check_folder_target(out, kind=kind, force=force)  # again: it may have changed",
     "        pass  # again: it may have changed", f"{T_IO}"),
    ("conv-rtol", "scara_pin/core/document.py", "CONVERGENCE_RTOL = 0.01", "CONVERGENCE_RTOL = 0.1",
     f"{T_REP}"),
    ("table-quotes-coarse", "scara_pin/core/document.py",
     "        self.coarse, self.rows = self.rows, self.fine\n",
     "        self.coarse = self.rows\n", f"{T_REP} {T_VER}"),
    ("tie-rule", "scara_pin/report/verdicts.py",
     "    if abs(x - y) <= table.uncertainty(metric, **a) + table.uncertainty(metric, **b):",
     "    if abs(x - y) < 0.0:", f"{T_VER}"),
    ("margin-geo", "scara_pin/report/verdicts.py", "means[robot] = float(np.exp(np.mean(np.log(x))))",
     "means[robot] = float(np.mean(x))", f"{T_VER}"),
    # gain rule and stability
    ("rule-viscous", "scara_pin/design/gain_rule.py",
     "kd = np.maximum(2 * zeta * np.sqrt(kp * inertia) - b, 0.0)",
     "kd = np.maximum(2 * zeta * np.sqrt(kp * inertia), 0.0)", f"{T_GAIN}"),
    ("rule-friction-bound", "scara_pin/design/gain_rule.py", "kp = np.maximum(inertia * w**2, fs / bound)",
     "kp = inertia * w**2", f"{T_GAIN}"),
    ("rule-margin", "scara_pin/design/gain_rule.py", "GAIN_MARGIN = 2.0", "GAIN_MARGIN = 1.0", f"{T_GAIN}"),
    ("rule-coupled", "scara_pin/design/gain_rule.py",
     "    free = 1.0 / np.diagonal(np.linalg.inv(M), axis1=1, axis2=2)",
     "    free = np.diagonal(M, axis1=1, axis2=2)", f"{T_GAIN}"),
    ("derivative-scale", "scara_pin/design/gain_rule.py", "    aug[:, :n, :n] = -Minv * b",
     "    aug[:, :n, :n] = Minv * b", f"{T_GAIN}"),
    ("zoh-gamma", "scara_pin/design/stability.py", "        W[:2 * n, :2 * n] = Phi + Gamma @ K",
     "        W[:2 * n, :2 * n] = Phi + T * aug[:2 * n, 2 * n:] @ K", f"{T_GAIN}"),
    ("stability-worst", "scara_pin/design/stability.py", "        return self.worst < (1.0 if self.control_rate is not None else 0.0)",
     "        return self.worst <= (1.1 if self.control_rate is not None else 0.0)", f"{T_GAIN}"),
    # actuators, timing, cycle
    ("armature-n", "scara_pin/model/actuators.py", "return self.motor.rotor_inertia * self.transmission.n ** 2",
     "return self.motor.rotor_inertia * self.transmission.n", f"{T_ACT}"),
    ("torque-eta", "scara_pin/model/actuators.py", "        return t.efficiency * t.n * self.motor.peak_torque",
     "        return t.n * self.motor.peak_torque", f"{T_ACT}"),
    ("screw-n", "scara_pin/model/actuators.py",
     "return self.ratio if self.ratio is not None else 2 * math.pi / self.lead",
     "return self.ratio if self.ratio is not None else 1.0 / self.lead", f"{T_ACT}"),
    ("timing-viscous", "scara_pin/motion/timing.py", "    tau_use = tau_lim - kb * v_use", "    tau_use = tau_lim",
     f"{T_ACT}"),
    ("timing-ddq", "scara_pin/motion/timing.py", "    ddq = q1 * sdd[:, None] + q2 * (sd**2)[:, None]",
     "    ddq = q1 * sdd[:, None]", f"{T_ACT}"),
    ("cycle-rise", "scara_pin/motion/cycle.py", "RISE, ACROSS = 0.025, 0.305", "RISE, ACROSS = 0.025, 0.300",
     f"{T_ACT}"),
    ("cycle-blend", "scara_pin/motion/cycle.py", "             arc((y0 + r, z1 - r), np.pi, np.pi / 2),",
     "             arc((y0 + r, z1 - r), np.pi, 0.0),", f"{T_ACT}"),
    # the study's tables and the reproduction
    ("published-typo", "scara_pin/study/published.py", '"pd-smc": (10.27, 93.47, 13.39, 7.66)',
     '"pd-smc": (10.27, 93.47, 13.39, 7.69)', f"{T_PUB}"),
    ("repro-tolerance", "scara_pin/study/reproduction.py", "TOLERANCE = 0.05", "TOLERANCE = 0.10",
     f"{T_REP}"),
    ("repro-zero", "scara_pin/study/reproduction.py", "        return abs(value) < 5e-5", "        return True",
     f"{T_REP}"),
    ("nominal-payload", "scara_pin/sim/simulate.py", "payload=spec.nominal_payload, actuators=spec.actuators)",
     "payload=spec.payload, actuators=spec.actuators)", f"{T_NOM}"),
    ("yaw-sum", "scara_pin/model/kinematics.py", "    yaw = np.angle(np.exp(1j * (t1 + te + t4)))",
     "    yaw = np.angle(np.exp(1j * (t1 + t4)))", f"{T_SIM} {T_KIN}"),
    # this session's code: the compiled closed-form plant, the packed sampled loop, the
    # figures, the viewer's camera, the forked call
    ("plant-fd-step", "scara_pin/dynamics/plant.py", "            w[a] = acc / (2.0 * h)",
     "            w[a] = acc / h", f"{T_THE}"),
    ("plant-b-sign", "scara_pin/dynamics/plant.py", "                B[a, j] -= Mi[a, b] * d[b]",
     "                B[a, j] += Mi[a, b] * d[b]", f"{T_THE}"),
    ("sampled-last-instant", "scara_pin/engine/kernels.py",
     "    if k % control_every == 0 and k < P[2]:",
     "    if k % control_every == 0 and k < P[2] - control_every:", f"{T_ENG} {T_SIM}"),
    ("figure-power", "scara_pin/sim/figures.py", "    k = int(np.floor(np.log10(peak)))",
     "    k = int(np.ceil(np.log10(peak)))", f"{T_MET}"),
    ("camera-frame", "scara_pin/viz/scene.py", "    return np.array([x, z, -y])",
     "    return np.array([x, y, z])", f"{T_VIZ}"),
    # the compiled and generated dynamics and the compiled loop
    ("chain-w-sign", "scara_pin/dynamics/chain.py", "da = _sub(_mcross(Sj, vk), _scale(w, 2.0))",
     "da = _sub(_mcross(Sj, vk), _scale(w, 1.0))", T_CHAIN),
    ("chain-armature", "scara_pin/dynamics/chain.py", "M[j, j] = _dot(_get(S, j), Fj) + rows[j, _ARMATURE]",
     "M[j, j] = _dot(_get(S, j), Fj)", T_CHAIN),
    ("chain-branch-zero", "scara_pin/dynamics/chain.py",
     "            dtdq[k, j] = 0.0\n            dtdv[k, j] = 0.0\n", "            pass\n", T_CHAIN),
    ("chain-coriolis", "scara_pin/dynamics/chain.py",
     "ai = _add(ap, _add(_scale(Si, ddq[i]), _scale(_mcross(vi, Si), dq[i])))",
     "ai = _add(ap, _scale(Si, ddq[i]))", T_CHAIN),
    ("codegen-fold-one", "scara_pin/dynamics/codegen.py", "            if o == 1:\n                return self",
     "            if o == 2:\n                return self", T_CHAIN),
    ("codegen-check", "scara_pin/dynamics/codegen.py", "            if not np.allclose(a, b, rtol=0.0,",
     "            if False and not np.allclose(a, b, rtol=0.0,", T_CHAIN),
    ("fused-aba-state", "scara_pin/engine/kernels.py",
     "        if _call_aba(aba, par, q1, q1 + 8 * n, tau2, ddq) == 0:",
     "        if _call_aba(aba, par, q, q + 8 * n, tau2, ddq) == 0:", f"{T_CHAIN} {T_ENG}"),
    ("forked-error", "scara_pin/core/processes.py", "        if status == \"error\":\n            raise value",
     "        if status == \"error\":\n            return value", f"{T_PROC}"),
]
