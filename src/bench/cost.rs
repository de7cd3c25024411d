//! `bench cost`: random batches scored by each backend side by side.

use serde::Serialize;

use crate::rng::Rng;

/// One row of `bench cost`: one backend on one batch size.
#[derive(Debug, Clone, Serialize)]
pub struct CostBenchRow {
    pub backend: String,
    pub grasps: usize,
    pub samples: usize,
    pub points: usize,
    pub planes: usize,
    /// Seconds to make the batch resident for re-scoring (the GPU's upload; the CPU keeps
    /// a pointer and the centres of its small frames' spheres).
    pub upload_s: f64,
    /// Seconds of the scoring itself (for the GPU: submit to finish, on the host).
    pub kernel_s: f64,
    /// The same best score's kernels in the device's own time (GPU timestamps), where
    /// the adapter has them.
    pub device_kernel_s: Option<f64>,
    /// GPU backends: the passes over the frames and obstacles a score took (more than 1
    /// where the adapter's loop limit split them).
    pub score_passes: Option<u32>,
    /// Seconds to read the results back (GPU only).
    pub readback_s: f64,
    /// (grasp, step) samples per second over kernel + readback.
    pub samples_per_s: f64,
    /// Plane evaluations (point x plane) per second over the kernel.
    pub plane_evaluations_per_s: f64,
    /// Resident bytes read per second over the kernel (GB/s): frame poses, or what the
    /// backend keeps instead ([`crate::cost::CostBackend::read_bytes`]).
    pub gb_per_s: f64,
}

/// A seeded random frame pose in the workspace: any turn, within 0.6 m of the base in
/// x and y, 0 to 1 m up.
pub fn random_pose(rng: &mut Rng) -> crate::batch::PackedPose {
    let rot = nalgebra::Rotation3::from_euler_angles(
        rng.uniform(-3.1, 3.1),
        rng.uniform(-1.5, 1.5),
        rng.uniform(-3.1, 3.1),
    );
    let t = nalgebra::Translation3::new(
        rng.uniform(-0.6, 0.6),
        rng.uniform(-0.6, 0.6),
        rng.uniform(0.0, 1.0),
    );
    crate::batch::PackedPose::from_pose(&crate::robot::Pose::from_parts(t, rot))
}

/// The frames a random batch spreads its spheres over (like an arm's moving frames).
pub const RANDOM_FRAMES: usize = 8;

/// A seeded random posed batch: `points` spheres (radius up to 6 cm, within 0.15 m of
/// their frame's origin) over [`RANDOM_FRAMES`] frames, each frame at a random pose in
/// the workspace at each of `samples` steps of `grasps` rows; and `boxes` random boxes
/// (6 planes each).
pub fn random_cost_case(
    grasps: usize,
    samples: usize,
    points: usize,
    boxes: usize,
    seed: u64,
) -> (crate::batch::Batch, crate::batch::PackedObstacles) {
    let mut rng = Rng::new(seed);
    let frames = RANDOM_FRAMES.min(points.max(1));
    let mut per_frame = vec![Vec::new(); frames];
    for j in 0..points {
        per_frame[j * frames / points.max(1)].push(crate::batch::PackedPoint {
            x: rng.uniform(-0.15, 0.15) as f32,
            y: rng.uniform(-0.15, 0.15) as f32,
            z: rng.uniform(-0.15, 0.15) as f32,
            r: rng.uniform(0.0, 0.06) as f32,
        });
    }
    let mut batch =
        crate::batch::Batch::zeros(grasps, samples, crate::batch::SphereTable::new(&per_frame));
    for p in batch.poses.iter_mut() {
        *p = random_pose(&mut rng);
    }
    let planes: Vec<Vec<[f64; 4]>> = (0..boxes)
        .map(|_| {
            let c = [
                rng.uniform(-0.5, 0.5),
                rng.uniform(-0.5, 0.5),
                rng.uniform(0.1, 0.9),
            ];
            let rot = nalgebra::Rotation3::from_euler_angles(0.0, 0.0, rng.uniform(-3.0, 3.0));
            crate::scene::box_planes(c, [0.15, 0.15, 0.3], &rot)
        })
        .collect();
    (
        batch,
        crate::batch::PackedObstacles::new(planes.iter().map(|p| p.as_slice())),
    )
}

/// Score the same batch with `backend`: upload once, one warm-up score, then the
/// fastest of three, split as the backend times itself (upload, kernel, readback).
pub fn time_backend(
    backend: &mut dyn crate::cost::CostBackend,
    batch: std::sync::Arc<crate::batch::Batch>,
    obstacles: &crate::batch::PackedObstacles,
) -> crate::Result<CostBenchRow> {
    let params = crate::cost::CostParams::default();
    backend.load(batch.clone())?;
    // scored again and again: what a live session keeps is built (and timed) here
    backend.prepare_rescoring()?;
    let upload = backend.timing().upload_s;
    backend.score(obstacles, &params)?;
    let mut best = (f64::INFINITY, 0.0, None);
    for _ in 0..3 {
        backend.score(obstacles, &params)?;
        let t = backend.timing();
        if t.kernel_s + t.readback_s < best.0 + best.1 {
            best = (t.kernel_s, t.readback_s, t.device_kernel_s);
        }
    }
    let mut row = cost_row(
        backend.name(),
        &batch,
        read_bytes(backend, &batch),
        obstacles.planes.len(),
        upload,
        best.0,
        best.1,
    );
    row.device_kernel_s = best.2;
    row.score_passes = backend.timing().score_passes;
    Ok(row)
}

/// A `bench cost` row from its timings.
pub fn cost_row(
    backend: String,
    batch: &crate::batch::Batch,
    read_bytes: u64,
    planes: usize,
    upload: f64,
    kernel: f64,
    readback: f64,
) -> CostBenchRow {
    let evals = (batch.rows * batch.steps * batch.points() * planes) as f64;
    CostBenchRow {
        backend,
        grasps: batch.rows,
        samples: batch.steps,
        points: batch.points(),
        planes,
        upload_s: upload,
        kernel_s: kernel,
        device_kernel_s: None,
        score_passes: None,
        readback_s: readback,
        samples_per_s: (batch.rows * batch.steps) as f64 / (kernel + readback).max(1e-12),
        plane_evaluations_per_s: evals / kernel.max(1e-12),
        gb_per_s: read_bytes as f64 / kernel.max(1e-12) / 1e9,
    }
}

/// The bytes one score of `backend` reads of its resident `batch` (see
/// [`crate::cost::CostBackend::read_bytes`]).
pub fn read_bytes(backend: &dyn crate::cost::CostBackend, batch: &crate::batch::Batch) -> u64 {
    backend
        .read_bytes()
        .unwrap_or(std::mem::size_of_val(batch.poses.as_slice()) as u64)
}
