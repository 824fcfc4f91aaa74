//! How a ring is resolved around the circumference: the seam between the pack (gas network, liner, oil
//! books, cycles) and a ring's own mechanics.
//!
//! A ring is a set of circumferential stations; at each one its lands run their face film on the liner
//! and the station's film quantities (per unit circumference) count for the arc of the circumference the
//! station stands for. The 2D ring ([`RingStructure::Section2D`]) is the same all the way round: one station
//! for the whole circumference π D, its section carrying the axial dynamics and the twist. A curved-beam
//! ring (issue 17 §2) will be another variant with N stations and their own lift, twist and film.
use std::f64::consts::PI;

/// A circumferential station of a ring.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Station {
    /// Angle from the ring gap, rad (the station's centre).
    pub theta: f64,
    /// Arc of the ring's circumference the station stands for, m (the stations' arcs add up to π D).
    pub arc_length: f64,
}

/// The structural model of a ring.
#[derive(Debug, Clone, PartialEq)]
pub enum RingStructure {
    /// Axisymmetric ring (the 2D model): one section stands for the whole circumference, one station of
    /// length π D.
    Section2D {
        /// The ring's circumference on the liner, π D, m.
        circumference: f64,
    },
}

impl RingStructure {
    /// The 2D ring in a bore of diameter `bore` (m).
    pub fn section_2d(bore: f64) -> Self {
        RingStructure::Section2D {
            circumference: PI * bore,
        }
    }

    /// The ring's stations, from the gap round.
    pub fn stations(&self) -> Vec<Station> {
        match self {
            RingStructure::Section2D { circumference } => vec![Station {
                theta: PI,
                arc_length: *circumference,
            }],
        }
    }
}
