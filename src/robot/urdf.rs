//! A six-axis arm from a URDF file: the serial chain of revolute joints from the root
//! link to the flange, fixed joints folded into the next joint's origin.
//!
//! Read with roxmltree (a well-kept XML parser without dependencies, with a node limit,
//! no DTD and a guard against entity expansion) rather than a URDF crate: a URDF crate
//! brings three XML parsers, none with limits, and only six elements are needed here —
//! `<robot>`, its `<link>`s and `<joint>`s with their `<origin>`, `<axis>` and
//! `<limit>`. Meshes, inertia and collision geometry are not used.
//!
//! The chain: from the link that is no joint's child, at each link the child joint with
//! the most revolute joints below it (side branches such as sensor frames are left
//! out), until no revolute joint follows. Fixed joints before a revolute joint compose
//! into its origin; those after the last one (`tool0`, `flange`) are left out, so the
//! flange is the last revolute joint's child link, as for the built-in MH5.

use std::collections::BTreeMap;

use nalgebra::Vector3;

use super::model::{rpy, to_rpy, Joint, Pose, Robot};

/// The most XML nodes a URDF may have: far more than any arm's description.
const MAX_NODES: u32 = 200_000;
/// The most joints: an arm with its tools and sensors has a few dozen. It also bounds
/// the depth of the walk down the tree.
const MAX_JOINTS: usize = 1000;

#[derive(Debug, Clone)]
struct RawJoint {
    name: String,
    kind: String,
    parent: String,
    child: String,
    origin: Pose,
    axis: [f64; 3],
    limit: Option<(f64, f64, f64)>,
    at: String,
}

/// Why a URDF gives no six-axis arm.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UrdfError {
    #[error("not a URDF: {0}")]
    NotXml(String),
    #[error("not a URDF: the root element is <{0}>, not <robot>")]
    NotRobot(String),
    /// A joint's element is wrong; `at` is its line:column.
    #[error("{at}: joint {joint:?}{}{problem}", problem.separator())]
    Joint {
        at: String,
        joint: String,
        problem: JointProblem,
    },
    #[error("{0} joints; asmplan reads URDFs of at most {MAX_JOINTS}")]
    TooManyJoints(usize),
    #[error("the joints form {} trees (roots {}); one serial arm is needed", roots.len(), roots.join(", "))]
    NotOneTree { roots: Vec<String> },
    #[error("the arm from {root} has {} revolute joints ({}); a six-axis arm is needed", joints.len(), joints.join(", "))]
    NotSixAxes { root: String, joints: Vec<String> },
}

/// What is wrong with one `<joint>`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JointProblem {
    #[error("{what} = {text:?}: {word:?} is not a number")]
    NotANumber {
        what: String,
        text: String,
        word: String,
    },
    #[error("{what} = {text:?}: expected {count} finite numbers")]
    Count {
        what: String,
        text: String,
        count: usize,
    },
    #[error("has no <{0} link=…>")]
    NoLink(&'static str),
    #[error("has no <limit>")]
    NoLimit,
    #[error("its <limit velocity> must be positive")]
    Velocity,
    #[error("its lower limit {lower} is not below its upper {upper}")]
    Limits { lower: f64, upper: f64 },
    #[error("its axis is zero")]
    ZeroAxis,
    #[error("is {0}; only revolute arms are supported")]
    Kind(String),
}

impl JointProblem {
    /// "joint "j" has no <limit>" and "joint "j" is prismatic" read as sentences;
    /// the rest follow a colon.
    fn separator(&self) -> &'static str {
        match self {
            JointProblem::NoLimit | JointProblem::Kind(_) => " ",
            _ => ": ",
        }
    }
}

fn numbers(s: &str, n: usize, what: &str) -> Result<Vec<f64>, JointProblem> {
    let v: Vec<f64> = s
        .split_whitespace()
        .map(|t| {
            t.parse::<f64>().map_err(|_| JointProblem::NotANumber {
                what: what.to_string(),
                text: s.to_string(),
                word: t.to_string(),
            })
        })
        .collect::<Result<_, _>>()?;
    if v.len() != n || v.iter().any(|x| !x.is_finite() || x.abs() > 1e6) {
        return Err(JointProblem::Count {
            what: what.to_string(),
            text: s.to_string(),
            count: n,
        });
    }
    Ok(v)
}

/// Parses a URDF into a six-axis arm.
///
/// # Errors
/// Not XML, not a `<robot>`, a chain that is not six revolute joints, a joint without
/// its limits — each naming the line.
pub fn parse_urdf(text: &str) -> Result<Robot, UrdfError> {
    let opt = roxmltree::ParsingOptions {
        allow_dtd: false,
        nodes_limit: MAX_NODES,
        ..roxmltree::ParsingOptions::default()
    };
    let doc = roxmltree::Document::parse_with_options(text, opt)
        .map_err(|e| UrdfError::NotXml(e.to_string()))?;
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(UrdfError::NotRobot(root.tag_name().name().to_string()));
    }
    let line = |n: roxmltree::Node| {
        let p = doc.text_pos_at(n.range().start);
        format!("{}:{}", p.row, p.col)
    };
    let mut joints: Vec<RawJoint> = Vec::new();
    for j in root
        .children()
        .filter(|n| n.has_tag_name("joint"))
        .take(MAX_JOINTS + 1)
    {
        let at = line(j);
        let name = j.attribute("name").unwrap_or("").to_string();
        let here = |problem| UrdfError::Joint {
            at: at.clone(),
            joint: name.clone(),
            problem,
        };
        let child_of = |tag: &str| j.children().find(|n| n.has_tag_name(tag));
        let link = |tag: &'static str| -> Result<String, UrdfError> {
            child_of(tag)
                .and_then(|n| n.attribute("link"))
                .map(str::to_string)
                .ok_or_else(|| here(JointProblem::NoLink(tag)))
        };
        let mut origin = Pose::identity();
        if let Some(o) = child_of("origin") {
            let xyz =
                numbers(o.attribute("xyz").unwrap_or("0 0 0"), 3, "origin xyz").map_err(here)?;
            let r =
                numbers(o.attribute("rpy").unwrap_or("0 0 0"), 3, "origin rpy").map_err(here)?;
            origin = Pose {
                p: Vector3::new(xyz[0], xyz[1], xyz[2]) * 1000.0,
                r: rpy(r[0], r[1], r[2]),
            };
        }
        let axis = match child_of("axis") {
            Some(a) => {
                let v =
                    numbers(a.attribute("xyz").unwrap_or("1 0 0"), 3, "axis xyz").map_err(here)?;
                [v[0], v[1], v[2]]
            }
            None => [1.0, 0.0, 0.0],
        };
        let limit = match child_of("limit") {
            Some(l) => {
                let get = |k: &str| -> Result<Option<f64>, JointProblem> {
                    l.attribute(k)
                        .map(|v| numbers(v, 1, &format!("limit {k}")).map(|v| v[0]))
                        .transpose()
                };
                let lower = get("lower").map_err(here)?;
                let upper = get("upper").map_err(here)?;
                let velocity = get("velocity").map_err(here)?;
                Some((
                    lower.unwrap_or(0.0),
                    upper.unwrap_or(0.0),
                    velocity.unwrap_or(0.0),
                ))
            }
            None => None,
        };
        joints.push(RawJoint {
            kind: j.attribute("type").unwrap_or("").to_string(),
            parent: link("parent")?,
            child: link("child")?,
            origin,
            axis,
            limit,
            at,
            name,
        });
    }
    if joints.len() > MAX_JOINTS {
        return Err(UrdfError::TooManyJoints(joints.len()));
    }
    let robot_name = root.attribute("name").unwrap_or("urdf").to_string();
    chain(&robot_name, &joints)
}

fn moves(kind: &str) -> bool {
    matches!(
        kind,
        "revolute" | "continuous" | "prismatic" | "floating" | "planar"
    )
}

fn chain(robot_name: &str, joints: &[RawJoint]) -> Result<Robot, UrdfError> {
    let by_parent: BTreeMap<&str, Vec<usize>> =
        joints
            .iter()
            .enumerate()
            .fold(BTreeMap::new(), |mut m, (i, j)| {
                m.entry(j.parent.as_str()).or_default().push(i);
                m
            });
    let children: std::collections::BTreeSet<&str> =
        joints.iter().map(|j| j.child.as_str()).collect();
    let roots: Vec<&str> = by_parent
        .keys()
        .copied()
        .filter(|p| !children.contains(p))
        .collect();
    let [root] = roots.as_slice() else {
        return Err(UrdfError::NotOneTree {
            roots: roots.iter().map(|r| r.to_string()).collect(),
        });
    };
    // Moving joints below each joint, counted leaves first (at most one pass per joint:
    // a link may be the parent of several joints, but the child of one).
    let mut below = vec![usize::MAX; joints.len()];
    fn count(
        i: usize,
        joints: &[RawJoint],
        by_parent: &BTreeMap<&str, Vec<usize>>,
        below: &mut [usize],
        depth: usize,
    ) -> usize {
        if below[i] != usize::MAX || depth > joints.len() {
            return below[i].min(joints.len());
        }
        let own = usize::from(moves(&joints[i].kind));
        let rest = by_parent.get(joints[i].child.as_str()).map_or(0, |c| {
            c.iter()
                .map(|&k| count(k, joints, by_parent, below, depth + 1))
                .max()
                .unwrap_or(0)
        });
        below[i] = own + rest;
        below[i]
    }
    let mut path = Vec::new();
    let mut link = *root;
    while let Some(next) = by_parent.get(link).and_then(|c| {
        c.iter().copied().max_by_key(|&k| {
            (
                count(k, joints, &by_parent, &mut below, 0),
                std::cmp::Reverse(k),
            )
        })
    }) {
        if below[next] == 0 || path.len() > joints.len() {
            break;
        }
        path.push(next);
        link = joints[next].child.as_str();
    }
    let mut out = Vec::new();
    let mut pending = Pose::identity();
    for &i in &path {
        let j = &joints[i];
        let refuse = |problem| UrdfError::Joint {
            at: j.at.clone(),
            joint: j.name.clone(),
            problem,
        };
        match j.kind.as_str() {
            "fixed" => pending = pending.then(&j.origin),
            "revolute" | "continuous" => {
                let origin = pending.then(&j.origin);
                pending = Pose::identity();
                let (lower, upper, speed) = match (j.kind.as_str(), j.limit) {
                    ("continuous", l) => (
                        -std::f64::consts::TAU,
                        std::f64::consts::TAU,
                        l.map_or(0.0, |l| l.2),
                    ),
                    (_, Some(l)) => l,
                    (_, None) => return Err(refuse(JointProblem::NoLimit)),
                };
                if speed <= 0.0 {
                    return Err(refuse(JointProblem::Velocity));
                }
                if lower >= upper {
                    return Err(refuse(JointProblem::Limits { lower, upper }));
                }
                let norm = j.axis.iter().map(|v| v * v).sum::<f64>().sqrt();
                if norm < 1e-9 {
                    return Err(refuse(JointProblem::ZeroAxis));
                }
                out.push(Joint {
                    name: j.name.clone(),
                    origin_mm: [origin.p.x, origin.p.y, origin.p.z],
                    origin_rpy: to_rpy(&origin.r),
                    axis: j.axis.map(|v| v / norm),
                    lower,
                    upper,
                    speed,
                });
            }
            other => return Err(refuse(JointProblem::Kind(other.to_string()))),
        }
    }
    if out.len() != 6 {
        return Err(UrdfError::NotSixAxes {
            root: root.to_string(),
            joints: out.iter().map(|j| j.name.clone()).collect(),
        });
    }
    // rpy → matrix → rpy loses nothing a pose needs, but tiny values from the round trip
    // would make a plain origin look rotated to the closed-form check: snap them.
    for j in &mut out {
        for v in j.origin_rpy.iter_mut().chain(j.origin_mm.iter_mut()) {
            if v.abs() < 1e-12 {
                *v = 0.0;
            }
        }
    }
    Ok(Robot {
        name: robot_name.to_string(),
        joints: out,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The MH5 as its URDF (the joints of ROS-Industrial's description, with the fixed
    /// `base_link → base` and `link_t → tool0` frames around them) is the built-in MH5.
    #[test]
    fn the_mh5_urdf_is_the_built_in_mh5() {
        let m = Robot::mh5();
        let mut s = String::from("<?xml version=\"1.0\"?>\n<robot name=\"motoman_mh5\">\n");
        let links = [
            "base_link",
            "link_s",
            "link_l",
            "link_u",
            "link_r",
            "link_b",
            "link_t",
            "tool0",
            "base",
        ];
        for l in links {
            s.push_str(&format!("<link name=\"{l}\"/>\n"));
        }
        for (k, j) in m.joints.iter().enumerate() {
            let o = j.origin_mm.map(|v| v / 1000.0);
            s.push_str(&format!(
                "<joint name=\"{}\" type=\"revolute\"><parent link=\"{}\"/><child link=\"{}\"/>\
                 <origin xyz=\"{} {} {}\" rpy=\"0 0 0\"/><axis xyz=\"{} {} {}\"/>\
                 <limit lower=\"{}\" upper=\"{}\" effort=\"100\" velocity=\"{}\"/></joint>\n",
                j.name,
                links[k],
                links[k + 1],
                o[0],
                o[1],
                o[2],
                j.axis[0],
                j.axis[1],
                j.axis[2],
                j.lower,
                j.upper,
                j.speed
            ));
        }
        s.push_str("<joint name=\"tool\" type=\"fixed\"><parent link=\"link_t\"/><child link=\"tool0\"/><origin xyz=\"0 0 0\" rpy=\"0 -1.5708 0\"/></joint>\n");
        s.push_str("<joint name=\"b\" type=\"fixed\"><parent link=\"base_link\"/><child link=\"base\"/></joint>\n</robot>\n");
        let r = parse_urdf(&s).unwrap();
        assert_eq!(r.name, "motoman_mh5");
        for (a, b) in r.joints.iter().zip(&m.joints) {
            assert_eq!(a.name, b.name);
            for k in 0..3 {
                assert!((a.origin_mm[k] - b.origin_mm[k]).abs() < 1e-9);
                assert_eq!(a.origin_rpy[k], 0.0);
                assert_eq!(a.axis[k], b.axis[k]);
            }
            assert_eq!((a.lower, a.upper, a.speed), (b.lower, b.upper, b.speed));
        }
    }

    #[test]
    fn unfit_urdfs_say_where_and_why() {
        let e = parse_urdf("<robot name=\"r\"><joint name=\"j\" type=\"prismatic\"><parent link=\"a\"/><child link=\"b\"/><limit lower=\"0\" upper=\"1\" velocity=\"1\"/></joint></robot>").unwrap_err();
        assert!(
            matches!(&e, UrdfError::Joint { problem: JointProblem::Kind(k), .. } if k == "prismatic"),
            "{e}"
        );
        let e = e.to_string();
        assert!(e.contains("1:17: joint \"j\" is prismatic"), "{e}");
        let e = parse_urdf("<robot><joint name=\"j\" type=\"revolute\"><parent link=\"a\"/><child link=\"b\"/></joint></robot>").unwrap_err().to_string();
        assert!(e.contains("joint \"j\" has no <limit>"), "{e}");
        let e = parse_urdf("<robot><joint name=\"j\" type=\"revolute\"><parent link=\"a\"/><child link=\"b\"/><origin xyz=\"0 nan 0\"/></joint></robot>").unwrap_err().to_string();
        assert!(e.contains("origin xyz"), "{e}");
        let e = parse_urdf("<robt/>").unwrap_err().to_string();
        assert!(e.contains("not <robot>"), "{e}");
        let e = parse_urdf("<!DOCTYPE r [<!ENTITY a \"aaaa\">]><robot/>")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("not a URDF"), "{e}");
    }
}
