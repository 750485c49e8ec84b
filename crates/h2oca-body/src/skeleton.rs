//! The SMPL and SMPL-H skeletons, and the SMPL-H to SMPL selection BEHAVE users need.
//!
//! BEHAVE's fits are SMPL-H (52 joints, pose of 156 values). The SMPL 24-joint skeleton keeps
//! joints 0-21 and takes SMPL-H's first index-finger joints (22 left, 37 right) for its hands,
//! as BEHAVE's own evaluation does (reference `behave-format.md` §3.1).

use std::borrow::Cow;

use crate::BodyError;

/// SMPL's 24 joint names, in index order.
pub const SMPL_JOINT_NAMES: [&str; 24] = [
    "pelvis",
    "left_hip",
    "right_hip",
    "spine1",
    "left_knee",
    "right_knee",
    "spine2",
    "left_ankle",
    "right_ankle",
    "spine3",
    "left_foot",
    "right_foot",
    "neck",
    "left_collar",
    "right_collar",
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hand",
    "right_hand",
];

/// SMPL's kinematic tree: the parent of each joint, `None` for the pelvis.
pub const SMPL_PARENTS: [Option<usize>; 24] = {
    const P: [i32; 24] = [
        -1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21,
    ];
    let mut out = [None; 24];
    let mut i = 1;
    while i < 24 {
        out[i] = Some(P[i] as usize);
        i += 1;
    }
    out
};

/// The SMPL-H joints that make up SMPL's 24: `0..=22` and `37`.
pub const SMPLH_TO_SMPL: [usize; 24] = [
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 37,
];

/// Joint names for a skeleton of `n` joints: SMPL's for 24, SMPL-H's for 52, else `joint_<k>`.
pub fn default_joint_names(n: usize) -> Vec<String> {
    const FINGERS: [&str; 5] = ["index", "middle", "pinky", "ring", "thumb"];
    match n {
        24 => SMPL_JOINT_NAMES.iter().map(|s| s.to_string()).collect(),
        52 => {
            let mut names: Vec<String> = SMPL_JOINT_NAMES[..22]
                .iter()
                .map(|s| s.to_string())
                .collect();
            for side in ["left", "right"] {
                for finger in FINGERS {
                    for k in 1..=3 {
                        names.push(format!("{side}_{finger}{k}"));
                    }
                }
            }
            names
        }
        _ => (0..n).map(|k| format!("joint_{k}")).collect(),
    }
}

/// SMPL-H joints (52) to SMPL's 24.
pub fn smplh_joints_to_smpl<T: Copy>(joints: &[T]) -> Result<Vec<T>, BodyError> {
    check_len("SMPL-H joints", joints.len(), 52)?;
    Ok(SMPLH_TO_SMPL.iter().map(|&j| joints[j]).collect())
}

/// The SMPL 72-value pose of a SMPL-H 156-value pose (axis-angle triples of joints `0..=22`
/// and `37`). Not `pose[..72]`, which would take a left-hand finger for the right hand.
pub fn smplh_pose_to_smpl(pose: &[f64]) -> Result<[f64; 72], BodyError> {
    check_len("SMPL-H pose", pose.len(), 156)?;
    let mut out = [0.0; 72];
    for (k, &j) in SMPLH_TO_SMPL.iter().enumerate() {
        out[3 * k..3 * k + 3].copy_from_slice(&pose[3 * j..3 * j + 3]);
    }
    Ok(out)
}

/// The inverse of [`smplh_pose_to_smpl`]: SMPL's hand rotations go to the first index-finger
/// joints; every other finger joint is left at rest.
pub fn smpl_pose_to_smplh(pose: &[f64]) -> Result<Vec<f64>, BodyError> {
    check_len("SMPL pose", pose.len(), 72)?;
    let mut out = vec![0.0; 156];
    for (k, &j) in SMPLH_TO_SMPL.iter().enumerate() {
        out[3 * j..3 * j + 3].copy_from_slice(&pose[3 * k..3 * k + 3]);
    }
    Ok(out)
}

/// A pose of 72 or 156 values fitted to a model of `joints` joints (24 or 52), converting
/// between SMPL and SMPL-H where they differ.
pub fn pose_for_model(pose: &[f64], joints: usize) -> Result<Cow<'_, [f64]>, BodyError> {
    match (pose.len(), joints) {
        (n, j) if n == 3 * j => Ok(Cow::Borrowed(pose)),
        (156, 24) => Ok(Cow::Owned(smplh_pose_to_smpl(pose)?.to_vec())),
        (72, 52) => Ok(Cow::Owned(smpl_pose_to_smplh(pose)?)),
        (n, j) => Err(BodyError::Length {
            what: "pose",
            expected: format!("3 x {j} joints = {}", 3 * j),
            got: n,
        }),
    }
}

pub(crate) fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), BodyError> {
    if got == expected {
        Ok(())
    } else {
        Err(BodyError::Length {
            what,
            expected: expected.to_string(),
            got,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smplh_selection_takes_joint_37_for_the_right_hand() {
        let pose: Vec<f64> = (0..156).map(f64::from).collect();
        let smpl = smplh_pose_to_smpl(&pose).unwrap();
        assert_eq!(smpl.len(), 72);
        assert_eq!(&smpl[..69], &pose[..69]);
        assert_eq!(&smpl[69..], &[111.0, 112.0, 113.0]);
        let back = smpl_pose_to_smplh(&smpl).unwrap();
        assert_eq!(smplh_pose_to_smpl(&back).unwrap(), smpl);
        assert!(back[69..111].iter().all(|&x| x == 0.0));
        let joints: Vec<usize> = (0..52).collect();
        assert_eq!(smplh_joints_to_smpl(&joints).unwrap()[23], 37);
        assert!(smplh_pose_to_smpl(&pose[..72]).is_err());
    }

    #[test]
    fn names_and_parents() {
        assert_eq!(SMPL_PARENTS[0], None);
        assert_eq!(SMPL_PARENTS[15], Some(12));
        assert_eq!(SMPL_PARENTS[23], Some(21));
        let h = default_joint_names(52);
        assert_eq!(h[22], "left_index1");
        assert_eq!(h[37], "right_index1");
        assert_eq!(h[51], "right_thumb3");
        assert_eq!(default_joint_names(3), ["joint_0", "joint_1", "joint_2"]);
    }

    #[test]
    fn pose_for_model_converts_or_explains() {
        assert_eq!(pose_for_model(&[0.0; 156], 24).unwrap().len(), 72);
        assert_eq!(pose_for_model(&[0.0; 72], 52).unwrap().len(), 156);
        let e = pose_for_model(&[0.0; 10], 24).unwrap_err().to_string();
        assert!(e.contains("72") && e.contains("10"), "{e}");
    }
}
