//! Where grasps come from: candidate generation from the object itself (paper section
//! II.A). `gripper.rs`: the parallel-jaw hand read from the URDF. `object.rs`: the
//! object as a mesh or a cloud (normals estimated where missing). `antipodal.rs`: the
//! antipodal sampler, checked by closing the hand on the object.

mod antipodal;
mod gripper;
mod object;

pub use antipodal::{AntipodalParams, Synthesis, SynthesisStats, SynthesizedGrasp, synthesize};
pub use gripper::{Finger, Gripper};
pub use object::{GraspObject, NORMAL_NEIGHBOURS, ObjectCloud};
