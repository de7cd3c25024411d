//! Where grasps come from: candidate generation from the object itself (paper section
//! II.A). `gripper.rs`: the two-finger hand and how its fingers move (`gripper_urdf.rs`
//! reads it from a URDF, `gripper_spec.rs` from a `[gripper]` table). `object.rs`: the
//! object as a mesh or a cloud (normals estimated where missing). `antipodal.rs`: the
//! antipodal sampler. `closing.rs`: the hand closed on the object, the check both
//! generators use. `features.rs`: surface frames and curvatures of a cloud.
//! `learned.rs`: the paper's method (eq. 1-5), contact models from a demonstration,
//! grasps by likelihood, the same check.

mod antipodal;
mod closing;
pub use closing::OPEN_MARGIN;
pub use kept::ForceClosure;
mod features;
mod gripper;
mod gripper_spec;
mod gripper_urdf;
mod kept;
mod learned;
mod object;

pub use antipodal::{
    AntipodalParams, MAX_COUNT, Synthesis, SynthesisStats, SynthesizedGrasp, synthesize,
};
pub use features::{CURVATURE_NEIGHBOURS, SurfaceFeatures, VIEW_POINTS, object_cloud};
pub use gripper::{ClosingStep, Finger, FingerMotion, FingerPart, Gripper};
pub use gripper_spec::GripperSpec;
pub use learned::{
    ContactModel, Demonstration, LearnedModel, LearnedParams, ModelEntry, generate, learn,
    log_rotation_kernel, read_demonstrations,
};
pub use object::{GraspObject, NORMAL_NEIGHBOURS, ObjectCloud};
