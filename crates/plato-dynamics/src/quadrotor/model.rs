//! [`Quadrotor`] as a [`Dynamics`]`<13, 12, 4>`: step, Jacobians,
//! integrate/difference on the tangent space, the motor box.

use super::*;

impl Dynamics<13, 12, 4> for Quadrotor {
    fn dt(&self) -> f64 {
        self.params.dt
    }

    fn step(&self, x: &State, u: &Control) -> State {
        let x0 = self.sanitize(x);
        let wr = self.wrench(&self.clamp_control(u));
        let h = self.params.dt;
        let z0 = x0.fixed_rows::<10>(index::ORIENTATION).into_owned();
        let k1 = self.reduced_derivative(&wr, &z0);
        let z2 = lin(&z0, 0.5 * h, &k1);
        let k2 = self.reduced_derivative(&wr, &z2);
        let z3 = lin(&z0, 0.5 * h, &k2);
        let k3 = self.reduced_derivative(&wr, &z3);
        let z4 = lin(&z0, h, &k3);
        let k4 = self.reduced_derivative(&wr, &z4);
        let mut out = rk4_result(&x0, [&z0, &z2, &z3, &z4], [&k1, &k2, &k3, &k4], h);
        Self::finish(&mut out, &orientation_wxyz(&x0));
        out
    }

    fn step_with_jacobians(
        &self,
        x: &State,
        u: &Control,
        fx: &mut SMatrix<f64, 12, 12>,
        fu: &mut SMatrix<f64, 12, 4>,
    ) -> State {
        // Compiled for AVX2 too, and run that way where the CPU has it. The
        // kernel has no fused multiply-adds and no reassociated sums, so the
        // result is the same to the bit on every path.
        pulp::Arch::new().dispatch(JacobianStep {
            quad: self,
            x,
            u,
            fx,
            fu,
        })
    }

    fn integrate(&self, x: &State, dx: &Tangent) -> State {
        let mut out = *x;
        for (s, t) in [
            (index::POSITION, index::TANGENT_POSITION),
            (index::VELOCITY, index::TANGENT_VELOCITY),
            (index::ANGULAR_VELOCITY, index::TANGENT_ANGULAR_VELOCITY),
        ] {
            for i in 0..3 {
                out[s + i] += dx[t + i];
            }
        }
        let dtheta = dx.fixed_rows::<3>(index::TANGENT_ROTATION).into_owned();
        let q = so3::mul(&orientation_wxyz(x), &so3::exp_rotation(&dtheta));
        let q = so3::normalize(&q).unwrap_or(q);
        out.fixed_rows_mut::<4>(index::ORIENTATION).copy_from(&q);
        out
    }

    fn difference(&self, x0: &State, x1: &State) -> Tangent {
        let mut d = Tangent::zeros();
        for (s, t) in [
            (index::POSITION, index::TANGENT_POSITION),
            (index::VELOCITY, index::TANGENT_VELOCITY),
            (index::ANGULAR_VELOCITY, index::TANGENT_ANGULAR_VELOCITY),
        ] {
            for i in 0..3 {
                d[t + i] = x1[s + i] - x0[s + i];
            }
        }
        let dq = so3::mul(&so3::conj(&orientation_wxyz(x0)), &orientation_wxyz(x1));
        let dq = so3::normalize(&dq).unwrap_or(dq);
        d.fixed_rows_mut::<3>(index::TANGENT_ROTATION)
            .copy_from(&so3::log_rotation(&dq));
        d
    }

    fn control_lower(&self) -> Control {
        Control::repeat(self.params.motor_speed_min)
    }

    fn control_upper(&self) -> Control {
        Control::repeat(self.params.motor_speed_max)
    }

    fn nominal_control(&self) -> Control {
        self.hover_control()
    }
}

impl Quadrotor {
    /// [`Dynamics::step_with_jacobians`]: the RK4 step and its exact tangent
    /// Jacobians (see the module docs). Always inlined, so that it is
    /// compiled inside each instruction set's dispatch target.
    #[inline(always)]
    fn step_with_jacobians_kernel(
        &self,
        x: &State,
        u: &Control,
        fx: &mut SMatrix<f64, 12, 12>,
        fu: &mut SMatrix<f64, 12, 4>,
    ) -> State {
        let x0 = self.sanitize(x);
        let wr = self.wrench(&self.clamp_control(u));
        let h = self.params.dt;
        let z0 = x0.fixed_rows::<10>(index::ORIENTATION).into_owned();
        let q0 = orientation_wxyz(&x0);

        let s0 = initial_sensitivities(&q0);

        let mut jac = StageJacobian {
            a: [[0.0; 10]; 10],
            b: [[0.0; 4]; 6],
        };
        let k1 = self.reduced_derivative_jac(&wr, &z0, &mut jac);
        let s2 = stage_first(&jac, &s0, 0.5 * h);
        let z2 = lin(&z0, 0.5 * h, &k1);
        let k2 = self.reduced_derivative_jac(&wr, &z2, &mut jac);
        let s3 = stage_next(&jac, &s2, &s0, 0.5 * h);
        let z3 = lin(&z0, 0.5 * h, &k2);
        let k3 = self.reduced_derivative_jac(&wr, &z3, &mut jac);
        let s4 = stage_next(&jac, &s3, &s0, h);
        let z4 = lin(&z0, h, &k3);
        let k4 = self.reduced_derivative_jac(&wr, &z4, &mut jac);
        let s_end = stage_last(&jac, [&s0, &s2, &s3, &s4], h);

        // p₊ = p + h/6 Σ wᵢ vᵢ, so its sensitivities are h/6 Σ wᵢ Sᵢ[v rows].
        let mut sp = [[0.0; NDIR]; 3];
        let c = h / 6.0;
        for (i, row) in sp.iter_mut().enumerate() {
            let r = 4 + i;
            for t in 0..NDIR {
                row[t] = c * (s0[r][t] + 2.0 * s2[r][t] + 2.0 * s3[r][t] + s4[r][t]);
            }
        }

        let mut out = rk4_result(&x0, [&z0, &z2, &z3, &z4], [&k1, &k2, &k3, &k4], h);
        let norm = Self::finish(&mut out, &q0);

        // Output rotation rows: dθ₊ = (2/|q̃|) Im(q₊* ⊗ dq̃) = G dq̃.
        let g = match norm {
            Some(n) => (2.0 / n) * so3::im_conj_left(&orientation_wxyz(&out)),
            None => Matrix3x4::zeros(),
        };
        let mut sq = [[0.0; NDIR]; 3];
        for i in 0..3 {
            for j in 0..4 {
                axpy(&mut sq[i], g[(i, j)], &s_end[j]);
            }
        }

        let rows: [&[f64; NDIR]; 12] = [
            &sp[0], &sp[1], &sp[2], &sq[0], &sq[1], &sq[2], &s_end[4], &s_end[5], &s_end[6],
            &s_end[7], &s_end[8], &s_end[9],
        ];
        assemble(&rows, fx, fu);
        out
    }
}

/// Initial sensitivities of the reduced state `(q, v, ω)` to `[dθ, dv, dω,
/// du]`: `dq = ½ Ξ(q) dθ`, identity blocks for `dv` and `dω`.
#[inline(always)]
fn initial_sensitivities(q0: &nalgebra::Vector4<f64>) -> Sens {
    let mut s0: Sens = [[0.0; NDIR]; 10];
    let xi0 = so3::xi(q0);
    for (i, row) in s0.iter_mut().enumerate().take(4) {
        for j in 0..3 {
            row[j] = 0.5 * xi0[(i, j)];
        }
    }
    for i in 0..3 {
        s0[4 + i][3 + i] = 1.0;
        s0[7 + i][6 + i] = 1.0;
    }
    s0
}

/// Writes `fx` and `fu` from the output sensitivity rows (tangent rows
/// `[dp, dθ, dv, dω]`); the sensitivity columns `[dθ, dv, dω, du]` map to
/// `fx` columns 3..12 and `fu`. Nothing depends on p except p₊ itself: the
/// first three columns of `fx` are `[I; 0]`.
#[inline(always)]
fn assemble(
    rows: &[&[f64; NDIR]; 12],
    fx: &mut SMatrix<f64, 12, 12>,
    fu: &mut SMatrix<f64, 12, 4>,
) {
    for c in 0..3 {
        for i in 0..12 {
            fx[(i, c)] = if i == c { 1.0 } else { 0.0 };
        }
    }
    for (i, row) in rows.iter().enumerate() {
        for c in 0..9 {
            fx[(i, 3 + c)] = row[c];
        }
        for c in 0..4 {
            fu[(i, c)] = row[9 + c];
        }
    }
}

/// The arguments of [`Dynamics::step_with_jacobians`], for the instruction-set
/// dispatch (its body must be inlined into each target, which a closure's is
/// not).
struct JacobianStep<'a> {
    quad: &'a Quadrotor,
    x: &'a State,
    u: &'a Control,
    fx: &'a mut SMatrix<f64, 12, 12>,
    fu: &'a mut SMatrix<f64, 12, 4>,
}

impl pulp::WithSimd for JacobianStep<'_> {
    type Output = State;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> State {
        self.quad
            .step_with_jacobians_kernel(self.x, self.u, self.fx, self.fu)
    }
}
