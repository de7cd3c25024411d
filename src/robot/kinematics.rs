//! Forward kinematics and geometric Jacobians (f64), allocation-free per call.
//!
//! All poses and Jacobians are in the chain's base-link frame. Jacobian rows are
//! `[v_x, v_y, v_z, w_x, w_y, w_z]`: linear velocity of the point (m/s per unit
//! joint rate) above angular velocity (rad/s).

use nalgebra::{Matrix6xX, Point3, Vector3};

use super::model::{Chain, DofKind};
use super::pose::Pose;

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

#[inline(always)]
fn apply_dof(m: &mut Pose, kind: DofKind, q: f64) {
    match kind {
        DofKind::Revolute => {
            let (s, c) = super::trig::sin_cos(q);
            let r = m.rotation.matrix_mut_unchecked();
            for row in 0..3 {
                let a = r[(row, 0)];
                let b = r[(row, 1)];
                r[(row, 0)] = c * a + s * b;
                r[(row, 1)] = c * b - s * a;
            }
        }
        DofKind::Prismatic => {
            let z = m.rotation.matrix().column(2).into_owned();
            m.translation.vector += z * q;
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
        let mut m = Pose::identity();
        for (d, &qi) in self.dofs.iter().zip(q) {
            d.compose_pre(&mut m);
            apply_dof(&mut m, d.kind, qi);
        }
        m * self.links[self.tip_index()].moving_from_link
    }

    /// Fill `data.moving` only (enough for body points and Jacobians).
    pub fn forward_moving(&self, q: &[f64], data: &mut ChainData) {
        self.forward_moving_from(&Pose::identity(), q, data);
    }

    /// As [`Chain::forward_moving`], every pose premultiplied by `start` (`world_from_base`
    /// gives world-frame poses for the price of base-frame ones).
    pub fn forward_moving_from(&self, start: &Pose, q: &[f64], data: &mut ChainData) {
        let mut m = *start;
        for ((d, &qi), out) in self.dofs.iter().zip(q).zip(data.moving.iter_mut()) {
            d.compose_pre(&mut m);
            apply_dof(&mut m, d.kind, qi);
            *out = m;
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
