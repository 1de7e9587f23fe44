//! One control step of a training flight: the controllers the method
//! needs, who acts and who labels (the paper's Table I), the label, the
//! simulated step and the crash reset.

#[allow(clippy::wildcard_imports)]
use super::*;

impl Trainer {
    /// One control step of a training flight. Returns whether it crashed.
    pub(super) fn training_step(
        &mut self,
        iteration: usize,
        step: usize,
        beta: f64,
        gps: Option<(&LinearGaussianPrior<13, 12, 4>, usize, f64)>,
        observer: &mut dyn StepObserver,
        tally: &mut Tally,
    ) -> Result<bool, AlgoError> {
        let Trainer {
            active: config,
            method,
            quad,
            observer: obs_builder,
            policy,
            dataset,
            fits,
            flight,
            expert,
            teacher,
            label_solver,
            label_failures,
            diagnostics,
            lambda_now,
            rng_action,
            rng_obs,
            rng_mix,
            rng_cmd,
            obs,
            hover,
            ..
        } = self;
        let Some(flight) = flight.as_mut() else {
            return Ok(false);
        };
        let x = flight.x;
        let p = quadrotor::position(&x);
        flight.scene.advance(&p);
        let scene: &dyn Scene = flight.scene.as_ref();

        // Target velocity and the task cost.
        let command_values = flight.command.map(|c| [c.value.x, c.value.y]);
        let target = match &flight.command {
            Some(c) => Vector3::new(c.value.x, c.value.y, 0.0),
            None => config.cost.target_velocity(scene, &p),
        };
        let cost = TaskCost::from_valid(scene, config.cost, *hover, target);

        // Observation (always built: same noise consumption for every method).
        let cmd: &[f64] = match &command_values {
            Some(c) => c,
            None => &[],
        };
        obs_builder.build(scene, &x, cmd, rng_obs, obs)?;

        let fitted = *fits > 0;
        let lambda = match method {
            Method::Plato { .. } => *lambda_now,
            _ => method.lambda(),
        };
        let alpha = config.teacher.mpc.solver.temperature;
        let first_knot = config.teacher.adaptive == AdaptiveSolve::FirstKnot && alpha > 0.0;
        let (uses_prior, mixes) = match method {
            Method::Supervised => (false, false),
            Method::Dagger { .. } => (false, true),
            Method::DaggerCoaching { .. } => (fitted && lambda > 0.0, true),
            Method::Plato { .. } | Method::PlatoEpisodic { .. } => (fitted && lambda > 0.0, false),
            Method::MpcGps { .. } => (gps.is_some(), false),
        };
        let learner = if (uses_prior && !matches!(method, Method::MpcGps { .. })) || mixes {
            let a = policy
                .act(obs)
                .map_err(|e| AlgoError::component("plato-policy", e))?;
            Some(Gauss {
                mean: a.mean,
                covariance: a.covariance,
            })
        } else {
            None
        };

        // The controllers.
        let mut expert_g: Option<Gauss> = None;
        let mut adaptive_g: Option<Gauss> = None;
        let mut label_ok = true;
        // PLATO's label came from the label solver (else from an MPC).
        let mut label_from_solver = false;
        let mut kl = None;
        match method {
            Method::Supervised | Method::Dagger { .. } => {
                let e = timed(&mut tally.label_s, || {
                    expert.step(quad, &cost, &(), 0.0, &x)
                });
                label_ok = e.recovery != Some(Recovery::Nominal);
                expert_g = Some((&e).into());
            }
            Method::DaggerCoaching { .. } => {
                let e = timed(&mut tally.label_s, || {
                    expert.step(quad, &cost, &(), 0.0, &x)
                });
                let eg: Gauss = (&e).into();
                expert_g = Some(eg);
                label_ok = e.recovery != Some(Recovery::Nominal);
                if let (true, Some(l)) = (uses_prior, learner) {
                    let closed = (first_knot && e.recovery.is_none())
                        .then(|| adaptive_first_knot(&eg, &l, alpha, lambda, quad))
                        .flatten();
                    let a = match closed {
                        Some(a) => a,
                        None => {
                            let a = timed(&mut tally.teacher_s, || {
                                adaptive_step(teacher, quad, &cost, &l, lambda, &x)
                            });
                            label_ok = a.recovery != Some(Recovery::Nominal);
                            (&a).into()
                        }
                    };
                    kl = Some(gaussian_kl(&a.mean, &a.covariance, &l.mean, &l.covariance));
                    adaptive_g = Some(a);
                }
            }
            Method::Plato { .. } | Method::PlatoEpisodic { .. } if first_knot && uses_prior => {
                let e = timed(&mut tally.label_s, || {
                    expert.step(quad, &cost, &(), 0.0, &x)
                });
                let eg: Gauss = (&e).into();
                label_ok = e.recovery != Some(Recovery::Nominal);
                expert_g = Some(eg);
                if let Some(l) = learner {
                    let closed = if e.recovery.is_none() {
                        adaptive_first_knot(&eg, &l, alpha, lambda, quad)
                    } else {
                        None
                    };
                    // A failed expert solve gives no usable Q-function: the
                    // recovered expert action is executed instead.
                    if let Some(a) = closed {
                        kl = Some(gaussian_kl(&a.mean, &a.covariance, &l.mean, &l.covariance));
                        adaptive_g = Some(a);
                    }
                }
            }
            Method::Plato { .. } | Method::PlatoEpisodic { .. } => {
                if let (true, Some(l)) = (uses_prior, learner) {
                    let a = timed(&mut tally.teacher_s, || {
                        adaptive_step(teacher, quad, &cost, &l, lambda, &x)
                    });
                    kl = Some(gaussian_kl(&a.mean, &a.covariance, &l.mean, &l.covariance));
                    adaptive_g = Some((&a).into());
                    let label = if config.teacher.label_from_teacher_plan {
                        let plan = teacher.planned_controls();
                        match timed(&mut tally.label_s, || {
                            label_solver.solve(quad, &cost, &(), 0.0, &x, Some(plan))
                        }) {
                            Ok(sol) if label_accepted(sol) => Some(Gauss {
                                mean: quad.clamp_control(&sol.controls[0]),
                                covariance: sol.covariances[0],
                            }),
                            Ok(_) => {
                                tally.label_fallbacks += 1;
                                None
                            }
                            Err(_) => {
                                *label_failures += 1;
                                tally.label_fallbacks += 1;
                                None
                            }
                        }
                    } else {
                        None
                    };
                    label_from_solver = label.is_some();
                    tally.lambda_sum += lambda;
                    tally.lambda_count += 1;
                    expert_g = Some(match label {
                        Some(g) => g,
                        None => {
                            if config.teacher.label_from_teacher_plan {
                                // Its warm start is stale: solve cold.
                                expert.reset();
                            }
                            let e = timed(&mut tally.label_s, || {
                                expert.step(quad, &cost, &(), 0.0, &x)
                            });
                            label_ok = e.recovery != Some(Recovery::Nominal);
                            (&e).into()
                        }
                    });
                    let adaptation = &config.teacher.lambda_adaptation;
                    if adaptation.enabled() && adaptation.signal == RiseSignal::Plan {
                        let label_cost = if label_from_solver {
                            label_solver.solution().stats.task_cost
                        } else {
                            expert.solution().stats.task_cost
                        };
                        let teacher_cost = teacher.solution().stats.task_cost;
                        *lambda_now = adaptation.update(lambda, teacher_cost, label_cost);
                    }
                } else {
                    let e = timed(&mut tally.label_s, || {
                        expert.step(quad, &cost, &(), 0.0, &x)
                    });
                    label_ok = e.recovery != Some(Recovery::Nominal);
                    expert_g = Some((&e).into());
                }
            }
            Method::MpcGps { .. } => {
                if let Some((prior, t, lam)) = gps {
                    let view = Offset { prior, offset: t };
                    let a = timed(&mut tally.teacher_s, || {
                        teacher.step(quad, &cost, &view, lam, &x)
                    });
                    label_ok = a.recovery != Some(Recovery::Nominal);
                    if let Some(term) = view.term(0) {
                        let pm = term.mean_at(quad, &x);
                        kl = Some(gaussian_kl(&a.mean, &a.covariance, &pm, term.covariance));
                    }
                    adaptive_g = Some((&a).into());
                } else {
                    let e = timed(&mut tally.teacher_s, || {
                        teacher.step(quad, &cost, &(), 0.0, &x)
                    });
                    label_ok = e.recovery != Some(Recovery::Nominal);
                    expert_g = Some((&e).into());
                }
            }
        }

        // Which controller acts and which labels.
        let (executed_src, executed) = match method {
            Method::Supervised => (ActionSource::Expert, expert_g),
            Method::Dagger { .. } | Method::DaggerCoaching { .. } => {
                let draw: f64 = rng_mix.random();
                if draw < beta {
                    (ActionSource::Expert, expert_g)
                } else {
                    (ActionSource::Learner, learner)
                }
            }
            Method::Plato { .. } | Method::PlatoEpisodic { .. } | Method::MpcGps { .. } => {
                match adaptive_g {
                    Some(a) => (ActionSource::Adaptive, Some(a)),
                    None => (ActionSource::Expert, expert_g),
                }
            }
        };
        let (label_src, label) = match method {
            Method::Supervised
            | Method::Dagger { .. }
            | Method::Plato { .. }
            | Method::PlatoEpisodic { .. } => (ActionSource::Expert, expert_g),
            Method::DaggerCoaching { .. } | Method::MpcGps { .. } => match adaptive_g {
                Some(a) => (ActionSource::Adaptive, Some(a)),
                None => (ActionSource::Expert, expert_g),
            },
        };
        let Some(executed) = executed else {
            return Err(AlgoError::component(
                "plato-algos",
                "internal: no executed controller",
            ));
        };

        // Execute.
        let z = normal4(rng_action);
        let n = normal4(rng_action);
        let mut u = if config.sample_actions {
            sample(&executed, &z)
        } else {
            executed.mean
        };
        u += n * config.noise.control_rad_s;
        let u = quad.clamp_control(&u);
        let u = if u.iter().all(|v| v.is_finite()) {
            u
        } else {
            *hover
        };
        tally.cost_sum += {
            use plato_ilqg::Cost;
            let c = cost.stage_cost(0, &x, &u);
            if c.is_finite() { c.min(1e12) } else { 1e12 }
        };
        if executed_src == ActionSource::Learner {
            tally.learner_steps += 1;
        }
        if let Some(k) = kl.filter(|k| k.is_finite()) {
            tally.kl_sum += k;
            tally.kl_count += 1;
        }

        // Label.
        let mut labelled = None;
        if let Some(l) = label.filter(|_| label_ok)
            && let Some(prec) = precision_of(&l.covariance)
            && dataset.push(obs, l.mean, prec).is_ok()
        {
            labelled = Some(label_src);
        }

        if let Some(d) = diagnostics.as_mut()
            && label_from_solver
            && let Some(l) = &label
        {
            let teacher_mean = adaptive_g.as_ref().map_or(l.mean, |a| a.mean);
            d.shadow_expert(quad, &cost, &x, step, l, &teacher_mean);
        }
        if let Some(d) = diagnostics.as_mut()
            && d.samples_step(step)
        {
            let plan: &[Control] = if label_from_solver {
                &label_solver.solution().controls
            } else if label_src == ActionSource::Adaptive {
                teacher.planned_controls()
            } else {
                expert.planned_controls()
            };
            // Only a fitted learner is measured (DAgger queries the
            // untrained network in iteration 0).
            let learner_mean = match (&learner, *fits > 0) {
                (_, false) => None,
                (Some(l), true) => Some(l.mean),
                (None, true) => policy.act(obs).ok().map(|a| a.mean),
            };
            d.sample_training_step(
                quad,
                &cost,
                &x,
                plan,
                label.as_ref().filter(|_| label_ok).map(|g| &g.mean),
                &executed.mean,
                learner_mean.as_ref(),
            );
        }

        // Step the vehicle.
        let x_next = quad.step(&x, &u);
        let failed = failure(scene, &x_next, config);
        let crashed = failed.is_some();
        tally.steps += 1;
        {
            let info = StepInfo {
                iteration,
                step,
                state: &x,
                observation: obs,
                executed: executed_src,
                control: &u,
                labelled,
                label_mean: labelled.and(label.as_ref().map(|g| &g.mean)),
                learner_mean: learner.as_ref().map(|g| &g.mean),
                expert_mean: expert_g.as_ref().map(|g| &g.mean),
                adaptive_mean: adaptive_g.as_ref().map(|g| &g.mean),
                crashed,
            };
            observer.on_step(&info);
        }
        if let Some(f) = failed {
            match f {
                Failure::Crash => tally.crashes += 1,
                Failure::LeftEnvelope => tally.envelope_exits += 1,
            }
            if !method.is_episodic() {
                let from = if p.x.is_finite() { p.x } else { 0.0 };
                let cmd = flight.command.map(|c| c.value);
                flight.x =
                    safe_state_near(scene, from + config.reset.advance_m, config, cmd.as_ref())?;
                let np = quadrotor::position(&flight.x);
                flight.scene.advance(&np);
                expert.reset();
                teacher.reset();
                if let Some(d) = diagnostics.as_mut() {
                    d.reset_shadow();
                }
            }
        } else {
            flight.x = x_next;
        }
        if let (Some(c), Some(cc)) = (flight.command.as_mut(), config.commands.as_ref()) {
            c.update(cc, &quadrotor::velocity(&flight.x), quad.dt(), rng_cmd);
        }
        Ok(crashed)
    }
}
