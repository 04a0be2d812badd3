//! The tendon-driven three-finger gripper (section 3.3, Eq. 9–23, Table 3, Fig. 9–16):
//! the finger's dynamics and tendons ([`model`]), penalty contact with the object
//! ([`contact`]), the corrected two-phase impedance controller ([`control`]), the RK4
//! simulation ([`sim`]), finger.toml and gripper.toml ([`config`]), the hand of three
//! fingers ([`hand`]), the fingers mounted on a palm in 3D ([`spatial`]) with their
//! links as capsules ([`geometry`]) pressing with friction ([`friction`]) on a free
//! object ([`body`]), the 3D hand's grasp ([`hand3d`]), the grasp's
//! quality from its contacts ([`quality`], with the LP solver [`lp`]), parameter
//! sweeps ([`sweep`]), grasp.json ([`document`]) and the pictures of Fig. 14–16
//! ([`draw`]).

pub mod body;
pub mod config;
pub mod contact;
pub mod control;
pub mod document;
pub mod draw;
pub mod draw3d;
pub mod friction;
pub mod geometry;
pub mod hand3d;
pub mod hand_config;
pub mod lp;
pub mod model;
pub mod quality;
pub mod sim;
pub mod spatial;
pub mod sweep;
