//! Forward kinematics and geometric Jacobians (f64), allocation-free per call.
//!
//! All poses and Jacobians are in the chain's base-link frame. Jacobian rows are
//! `[v_x, v_y, v_z, w_x, w_y, w_z]`: linear velocity of the point (m/s per unit
//! joint rate) above angular velocity (rad/s).

use nalgebra::{Matrix3, Matrix6xX, Point3, Rotation3, Translation3, Vector3};

use super::model::{Chain, Dof, DofKind};
use crate::math::pose::Pose;
use crate::math::real::Real;

/// The geometric Jacobian, 6 x dof.
pub type Jacobian = Matrix6xX<f64>;

/// Per-thread scratch for one chain: make it with [`Chain::data`], reuse it.
#[derive(Debug, Clone)]
pub struct ChainData {
    /// `base_from_moving(i)` for each dof after its motion (canonical frames, z = axis).
    pub moving: Vec<Pose>,
    /// `base_from_link` for every entry of `Chain::links` (filled by [`Chain::forward`]).
    pub links: Vec<Pose>,
    /// Jacobian of the last `jacobian_*` call.
    pub jacobian: Jacobian,
}

/// A rigid transform over f64 or lanes ([`Real`]): `r[row][col]` and `t` (m). The
/// kinematics of the IK's LM step, in one lane or eight side by side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame<T> {
    pub r: [[T; 3]; 3],
    pub t: [T; 3],
}

impl<T: Real> Frame<T> {
    /// `pose` in every lane.
    #[inline(always)]
    pub fn splat(pose: &Pose) -> Self {
        let m = pose.rotation.matrix();
        let v = pose.translation.vector;
        Frame {
            r: std::array::from_fn(|i| std::array::from_fn(|j| T::splat(m[(i, j)]))),
            t: std::array::from_fn(|i| T::splat(v[i])),
        }
    }

    /// Put `pose` into lane `l`.
    #[inline(always)]
    pub fn set_lane(&mut self, l: usize, pose: &Pose) {
        let m = pose.rotation.matrix();
        for i in 0..3 {
            for j in 0..3 {
                self.r[i][j].set_lane(l, m[(i, j)]);
            }
            self.t[i].set_lane(l, pose.translation.vector[i]);
        }
    }

    /// Lane `l` as a pose.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> Pose {
        let r = &self.r;
        Pose::from_parts(
            Translation3::new(self.t[0].lane(l), self.t[1].lane(l), self.t[2].lane(l)),
            Rotation3::from_matrix_unchecked(Matrix3::new(
                r[0][0].lane(l),
                r[0][1].lane(l),
                r[0][2].lane(l),
                r[1][0].lane(l),
                r[1][1].lane(l),
                r[1][2].lane(l),
                r[2][0].lane(l),
                r[2][1].lane(l),
                r[2][2].lane(l),
            )),
        )
    }

    /// `self * c` for a constant transform `c`.
    #[inline(always)]
    pub fn then(&self, c: &Pose) -> Self {
        let k = T::splat;
        let cm = c.rotation.matrix();
        let ct = c.translation.vector;
        let r = &self.r;
        Frame {
            t: std::array::from_fn(|i| {
                self.t[i] + (r[i][0] * k(ct[0]) + r[i][1] * k(ct[1]) + r[i][2] * k(ct[2]))
            }),
            r: std::array::from_fn(|i| {
                std::array::from_fn(|j| {
                    r[i][0] * k(cm[(0, j)]) + r[i][1] * k(cm[(1, j)]) + r[i][2] * k(cm[(2, j)])
                })
            }),
        }
    }
}

impl Dof {
    /// `m * pre` (a signed permutation takes columns, the rest multiplies), then the
    /// joint's own motion by `q`.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // rows and columns, index for index
    pub(crate) fn advance<T: Real>(&self, m: &mut Frame<T>, q: T) {
        match &self.pre_columns {
            Some(cols) => {
                let k = T::splat;
                let v = self.pre.translation.vector;
                let r = m.r;
                for i in 0..3 {
                    m.t[i] = m.t[i] + (r[i][0] * k(v[0]) + r[i][1] * k(v[1]) + r[i][2] * k(v[2]));
                }
                for (j, &(c, sign)) in cols.iter().enumerate() {
                    for i in 0..3 {
                        m.r[i][j] = if sign < 0.0 { -r[i][c] } else { r[i][c] };
                    }
                }
            }
            None => *m = m.then(&self.pre),
        }
        match self.kind {
            DofKind::Revolute => {
                let (s, c) = q.sin_cos();
                for row in &mut m.r {
                    let (a, b) = (row[0], row[1]);
                    row[0] = c * a + s * b;
                    row[1] = c * b - s * a;
                }
            }
            DofKind::Prismatic => {
                for i in 0..3 {
                    m.t[i] = m.t[i] + m.r[i][2] * q;
                }
            }
        }
    }
}

impl Chain {
    /// Fresh scratch sized for this chain.
    pub fn data(&self) -> ChainData {
        ChainData {
            moving: vec![Pose::identity(); self.dof()],
            links: vec![Pose::identity(); self.links.len()],
            jacobian: Jacobian::zeros(self.dof()),
        }
    }

    /// `base_from_tip` for joint vector `q` (length checked by the caller, see
    /// [`Chain::check_q`]). No scratch, no allocation.
    pub fn tip_pose(&self, q: &[f64]) -> Pose {
        let mut m = Frame::<f64>::splat(&Pose::identity());
        for (d, &qi) in self.dofs.iter().zip(q) {
            d.advance(&mut m, qi);
        }
        m.then(&self.links[self.tip_index()].moving_from_link)
            .lane(0)
    }

    /// Fill `data.moving` only (enough for body points and Jacobians).
    pub fn forward_moving(&self, q: &[f64], data: &mut ChainData) {
        self.forward_moving_from(&Pose::identity(), q, data);
    }

    /// As [`Chain::forward_moving`], every pose premultiplied by `start` (`world_from_base`
    /// gives world-frame poses for the price of base-frame ones).
    pub fn forward_moving_from(&self, start: &Pose, q: &[f64], data: &mut ChainData) {
        let mut m = Frame::<f64>::splat(start);
        for ((d, &qi), out) in self.dofs.iter().zip(q).zip(data.moving.iter_mut()) {
            d.advance(&mut m, qi);
            *out = m.lane(0);
        }
    }

    /// `base_from_moving(i)` for every dof into `out`, in every lane of `q` at once
    /// (the same bits per lane as [`Chain::forward_moving`]).
    #[inline(always)]
    pub fn forward_frames<T: Real>(&self, q: &[T], out: &mut [Frame<T>]) {
        let mut m = Frame::<T>::splat(&Pose::identity());
        for ((d, &qi), out) in self.dofs.iter().zip(q).zip(out.iter_mut()) {
            d.advance(&mut m, qi);
            *out = m;
        }
    }

    /// `base_from_tip` from the frames [`Chain::forward_frames`] filled.
    #[inline(always)]
    pub fn tip_from_frames<T: Real>(&self, frames: &[Frame<T>]) -> Frame<T> {
        let l = &self.links[self.tip_index()];
        match l.moving {
            Some(i) => frames[i].then(&l.moving_from_link),
            None => Frame::splat(&l.moving_from_link),
        }
    }

    /// Fill `data.moving` and `data.links` (every chain and attached link frame).
    pub fn forward(&self, q: &[f64], data: &mut ChainData) {
        self.forward_moving(q, data);
        for (l, out) in self.links.iter().zip(data.links.iter_mut()) {
            *out = match l.moving {
                Some(i) => data.moving[i] * l.moving_from_link,
                None => l.moving_from_link,
            };
        }
    }

    /// The pose of the tip from `data` filled by `forward_moving`.
    pub fn tip_from_data(&self, data: &ChainData) -> Pose {
        let l = &self.links[self.tip_index()];
        match l.moving {
            Some(i) => data.moving[i] * l.moving_from_link,
            None => l.moving_from_link,
        }
    }

    /// Jacobian of a point `point` (base frame) rigidly carried by moving frame
    /// `moving` (`None`: fixed to the base, zero Jacobian), into `data.jacobian`.
    pub fn point_jacobian(&self, data: &mut ChainData, moving: Option<usize>, point: &Point3<f64>) {
        data.jacobian.fill(0.0);
        let Some(last) = moving else { return };
        for i in 0..=last {
            let m = &data.moving[i];
            let z: Vector3<f64> = m.rotation.matrix().column(2).into_owned();
            let mut col = data.jacobian.column_mut(i);
            match self.dofs[i].kind {
                DofKind::Revolute => {
                    let v = z.cross(&(point.coords - m.translation.vector));
                    col.fixed_rows_mut::<3>(0).copy_from(&v);
                    col.fixed_rows_mut::<3>(3).copy_from(&z);
                }
                DofKind::Prismatic => col.fixed_rows_mut::<3>(0).copy_from(&z),
            }
        }
    }

    /// Jacobian of the tip frame's origin, after `forward_moving`, into `data.jacobian`.
    pub fn tip_jacobian(&self, data: &mut ChainData) {
        let tip = self.tip_from_data(data);
        let moving = self.links[self.tip_index()].moving;
        self.point_jacobian(data, moving, &Point3::from(tip.translation.vector));
    }
}
