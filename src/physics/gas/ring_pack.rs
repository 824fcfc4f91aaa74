//! The gas network of a three-ring pack (thesis figure 2.4): combustion chamber and crankcase as
//! boundaries, six volume chambers between them, eleven orifices (plus the effect library's, below).
//!
//! Chambers, in [`CHAMBER_NAMES`] order: combustion (boundary), top land (piston-liner annulus between crown
//! and ring 1), groove behind ring 1, 2nd land, groove behind ring 2, 3rd land, groove behind ring 3 (oil
//! ring), crankcase (boundary).
//!
//! Orifices: `crown` (combustion → top land, the top-land annulus π D c unless `crevice_area` is given),
//! and per ring i with land above U, groove G and land below L:
//! * `gap i` U → L, area = end gap width × `end_gap_height` (per-step end gap, e.g. from
//!   [`super::EndGapThermal`]), ψ = `psi_end_gap[i]`;
//! * `upper flank i` U ↔ G, area = π D_f (h_leak + (1 − lift) c_ax), ψ = `psi_upper_flank[i]`: the
//!   clearance between the ring's upper face and the groove's upper flank, open while the ring sits low;
//! * `lower flank i` G ↔ L, area = π D_f (h_leak + lift c_ax), ψ = `psi_lower_flank[i]`: the ring's lower
//!   face on the groove's lower flank, sealed (h_leak) while the ring sits on it;
//!
//! with lift ∈ [0, 1] the ring's axial position in the groove (0 = on the lower flank, 1 = on the upper),
//! c_ax the groove's axial clearance, D_f = D − w_r the mean flank diameter and h_leak a leakage floor of a
//! seated flank; plus `oil drain` (groove 3 → crankcase, the drain holes of the oil-ring groove). These
//! are the three throttles per ring of thesis 3.4 ("at the top of the ring, at the bottom of the ring and
//! at the ring gap"), each with its own ψ (2.20), bounded 0.2 ≤ ψ ≤ 1 by thesis 3.5.
//!
//! With [`RingPackGeometry::oil_ring_drain`] given, the oil ring's path to the crankcase is one fixed
//! orifice: `gap 3` (3rd land → crankcase) takes that area and ψ instead of the oil ring's end gap, and
//! the groove's drain holes are closed (area 0), so the oil-ring groove only breathes through the ring's
//! flanks. Otherwise (the default) the oil ring has its end gap and its groove the drain holes.
//! Every orifice is signed, so reverse flow (blow-back, 2nd land above top land) needs no extra path.
//!
//! The effect library (issue 16 §1) adds fixed paths, none by default ([`RingPackGeometry::leaks`],
//! [`LeakPaths`]), each built into the network here and nowhere else:
//! * `bore distortion i` (i = 1, 2): land above ↔ land below ring i in parallel with the ring, a two-way
//!   orifice of fixed area: the local loss of sealing where the distorted bore leaves the ring's face;
//! * `reverse blowby`: 2nd land → top land past the top ring (its lower flank and gap), a one-way orifice
//!   ([`super::OrificeKind::OneWay`]) that conducts only while the 2nd land is at the higher pressure.
//! Flank flow is modelled as an orifice like the gaps (thesis 2.20); Namazian & Heywood (SAE 820088) use
//! laminar channel flow for a seated flank, which `flank_leak_height` stands in for.
use super::network::{ChamberId, GasNetwork, OrificeId};
use super::{GasError, GasProperties};
use std::f64::consts::PI;

/// Chamber names in index order of [`RingPackStep::pressures`].
pub const CHAMBER_NAMES: [&str; 8] = [
    "combustion",
    "top land",
    "groove 1",
    "2nd land",
    "groove 2",
    "3rd land",
    "groove 3",
    "crankcase",
];

/// Index of the combustion chamber in [`RingPackStep::pressures`].
pub const COMBUSTION: usize = 0;
/// Index of the top land.
pub const TOP_LAND: usize = 1;
/// Index of the 2nd land (between rings 1 and 2).
pub const LAND_2: usize = 3;
/// Index of the 3rd land (between rings 2 and 3).
pub const LAND_3: usize = 5;
/// Index of the crankcase.
pub const CRANKCASE: usize = 7;

/// Index of the groove behind ring `i` (0 = top ring) in [`RingPackStep::pressures`].
pub const fn groove(i: usize) -> usize {
    2 + 2 * i
}

/// Default discharge coefficient ψ of every orifice: a sharp-edged orifice (thesis 3.3 calibrates ψ).
pub const DEFAULT_PSI: f64 = 0.65;

/// Geometry and flow coefficients of the ring pack, SI. Arrays are per ring (0 = top ring, 1 = 2nd ring,
/// 2 = oil ring) or per land (0 = top land above ring 1, 1 = 2nd land, 2 = 3rd land).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RingPackGeometry {
    /// Bore D, m.
    pub bore: f64,
    /// Axial height of each land (top land: crown to ring 1 groove), m.
    pub land_height: [f64; 3],
    /// Radial piston-liner clearance of each land, m.
    pub land_clearance: [f64; 3],
    /// Axial ring height h_r, m.
    pub ring_height: [f64; 3],
    /// Radial ring wall width w_r, m.
    pub ring_radial_width: [f64; 3],
    /// Groove axial clearance c_ax = groove height − ring height, m.
    pub groove_axial_clearance: [f64; 3],
    /// Radial space between the ring's inner face and the groove root, m.
    pub groove_back_clearance: [f64; 3],
    /// Nominal (running) end gap width of each ring, m (per-step inputs override it).
    pub end_gap: [f64; 3],
    /// Effective depth of the end-gap flow channel (area = gap width × this), m.
    pub end_gap_height: [f64; 3],
    /// Equivalent orifice height of a seated (sealing) flank, m: the leakage floor.
    pub flank_leak_height: f64,
    /// Total flow area of the oil-ring groove drain holes to the crankcase, m² (0 = none).
    pub oil_drain_area: f64,
    /// Discharge coefficient ψ (thesis 2.20) of each ring's end gap.
    pub psi_end_gap: [f64; 3],
    /// ψ of each ring's upper flank clearance (land above ↔ groove).
    pub psi_upper_flank: [f64; 3],
    /// ψ of each ring's lower flank clearance (groove ↔ land below).
    pub psi_lower_flank: [f64; 3],
    /// ψ of the crown path (combustion chamber → top land).
    pub crevice_psi: f64,
    /// Flow area of the crown path, m², or `None`: the top-land annulus π (D − c) c.
    pub crevice_area: Option<f64>,
    /// ψ of the oil-ring groove drain holes.
    pub oil_drain_psi: f64,
    /// A fixed path from the 3rd land to the crankcase that replaces the oil ring's end gap and closes the
    /// groove drain holes (module doc), or `None`.
    pub oil_ring_drain: Option<FixedOrifice>,
    /// Given volume of each land chamber, m³, or `None`: the annulus of [`RingPackGeometry::land_volume`].
    pub land_volumes: [Option<f64>; 3],
    /// Given volume of each groove chamber, m³, or `None`: the computed groove volume.
    pub groove_volumes: [Option<f64>; 3],
    /// The optional paths of the effect library (module doc), none by default.
    pub leaks: LeakPaths,
}

/// The optional gas paths of the effect library (issue 16 §1; module doc), each a fixed orifice or `None`
/// (no path: the network is the one of thesis figure 2.4, bit for bit).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LeakPaths {
    /// Bore distortion at ring 1 (top land ↔ 2nd land) and ring 2 (2nd land ↔ 3rd land): a two-way leak in
    /// parallel with the ring (its area at the load point, see [`LoadLeak::at_load`]).
    pub bore_distortion: [Option<FixedOrifice>; 2],
    /// Reverse blow-by: a one-way path 2nd land → top land past the top ring, open only while the 2nd land
    /// is at the higher pressure.
    pub reverse_blowby: Option<FixedOrifice>,
}

/// A leak whose area grows with the engine load (bore distortion: thermal and gas-load distortion grow
/// with load): A = A0 + A1 × load fraction, with the discharge coefficient ψ (thesis 2.20).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadLeak {
    /// A0, the area at no load, m² (>= 0).
    pub area: f64,
    /// A1, the area added per unit load fraction (1 = 100 %), m² (>= 0).
    pub area_per_load: f64,
    /// Discharge coefficient ψ, (0, 1].
    pub psi: f64,
}

impl LoadLeak {
    /// The leak at load fraction `load` (1 = 100 %): a fixed orifice of area A0 + A1 × load, m².
    pub fn at_load(&self, load: f64) -> FixedOrifice {
        FixedOrifice {
            area: self.area + self.area_per_load * load,
            psi: self.psi,
        }
    }
}

/// An orifice of fixed area: area, m², and discharge coefficient ψ (thesis 2.20).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixedOrifice {
    /// Flow area, m² (> 0).
    pub area: f64,
    /// Discharge coefficient ψ, (0, 1].
    pub psi: f64,
}

impl Default for RingPackGeometry {
    /// physics.md's heavy-duty engine. Sources: bore 130 mm, ring heights 3.9 / 2.95 mm, end gaps
    /// 0.5–0.65 mm from physics.md; land heights 6 / 5 / 4 mm and land clearances 0.5 / 0.4 / 0.3 mm from the
    /// ranges of issue 5's brief (4–6 mm, 0.3–0.5 mm); oil-ring height 3.0 mm, radial walls 4.3 / 4.3 /
    /// 3.0 mm (≈ D/30), axial clearances 80 / 60 / 40 µm, back clearances 0.6 mm: typical heavy-duty
    /// values, our assumption; end-gap height = land clearance above the ring (the gap × crevice-clearance
    /// area of Namazian & Heywood, SAE 820088, as recalled); leakage floor 0.02 µm (a seated flank passes a
    /// few % of its gap's flow; our assumption); oil drain 4 holes of Ø 2 mm (assumption); ψ = C_d 0.65 for
    /// all ([`DEFAULT_PSI`]: sharp-edged orifice; thesis 3.3 calibrates ψ); the crown path the top-land
    /// annulus; volumes computed from the geometry; no fixed oil-ring drain.
    fn default() -> Self {
        RingPackGeometry {
            bore: 0.130,
            land_height: [6.0e-3, 5.0e-3, 4.0e-3],
            land_clearance: [0.5e-3, 0.4e-3, 0.3e-3],
            ring_height: [3.9e-3, 2.95e-3, 3.0e-3],
            ring_radial_width: [4.3e-3, 4.3e-3, 3.0e-3],
            groove_axial_clearance: [80e-6, 60e-6, 40e-6],
            groove_back_clearance: [0.6e-3, 0.6e-3, 0.6e-3],
            end_gap: [0.5e-3, 0.65e-3, 0.5e-3],
            end_gap_height: [0.5e-3, 0.4e-3, 0.3e-3],
            flank_leak_height: 0.02e-6,
            oil_drain_area: 4.0 * PI / 4.0 * 2.0e-3 * 2.0e-3,
            psi_end_gap: [DEFAULT_PSI; 3],
            psi_upper_flank: [DEFAULT_PSI; 3],
            psi_lower_flank: [DEFAULT_PSI; 3],
            crevice_psi: DEFAULT_PSI,
            crevice_area: None,
            oil_drain_psi: DEFAULT_PSI,
            oil_ring_drain: None,
            land_volumes: [None; 3],
            groove_volumes: [None; 3],
            leaks: LeakPaths::default(),
        }
    }
}

impl RingPackGeometry {
    /// Volume of land `i` (0 = top land; i > 2 is taken as 2), m³: the given one, else the annulus
    /// π (D − c) c h.
    pub fn land_volume(&self, i: usize) -> f64 {
        let i = i.min(2);
        if let Some(v) = self.land_volumes[i] {
            return v;
        }
        let c = self.land_clearance[i];
        PI * (self.bore - c) * c * self.land_height[i]
    }

    /// Volume of the groove behind ring `i`, m³: the given one, else the annulus behind the ring over the
    /// groove height plus the flank clearance over the ring's radial width (i > 2 is taken as 2).
    pub fn groove_volume(&self, i: usize) -> f64 {
        let i = i.min(2);
        if let Some(v) = self.groove_volumes[i] {
            return v;
        }
        let (w, b, cax) = (
            self.ring_radial_width[i],
            self.groove_back_clearance[i],
            self.groove_axial_clearance[i],
        );
        let d_back = self.bore - 2.0 * w - b;
        PI * d_back * b * (self.ring_height[i] + cax) + PI * (self.bore - w) * w * cax
    }

    /// Flow area of the crown path (combustion → top land), m²: the given one, else the top-land annulus
    /// π (D − c) c.
    pub fn crevice_flow_area(&self) -> f64 {
        self.crevice_area
            .unwrap_or(PI * (self.bore - self.land_clearance[0]) * self.land_clearance[0])
    }

    /// Mean flank circumference π (D − w_r) of ring `i`, m.
    fn flank_length(&self, i: usize) -> f64 {
        PI * (self.bore - self.ring_radial_width[i])
    }

    fn check(&self) -> Result<(), GasError> {
        let bad = |field: String, v: f64| GasError::Parameter {
            field,
            detail: format!("{v} must be finite and > 0"),
        };
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if !pos(self.bore) {
            return Err(bad("bore".into(), self.bore));
        }
        for i in 0..3 {
            for (name, v) in [
                ("land_height", self.land_height[i]),
                ("land_clearance", self.land_clearance[i]),
                ("ring_height", self.ring_height[i]),
                ("ring_radial_width", self.ring_radial_width[i]),
                ("groove_axial_clearance", self.groove_axial_clearance[i]),
                ("groove_back_clearance", self.groove_back_clearance[i]),
                ("end_gap_height", self.end_gap_height[i]),
            ] {
                if !pos(v) {
                    return Err(bad(format!("{name}[{i}]"), v));
                }
            }
            if !(self.end_gap[i].is_finite() && self.end_gap[i] >= 0.0) {
                return Err(bad(format!("end_gap[{i}]"), self.end_gap[i]));
            }
        }
        if 2.0 * (self.ring_radial_width.iter().cloned().fold(0.0, f64::max) + 1e-3) >= self.bore {
            return Err(GasError::Parameter {
                field: "ring_radial_width".into(),
                detail: "ring walls leave no piston: need 2 (w_r + back clearance) < bore".into(),
            });
        }
        for (name, v) in [
            ("flank_leak_height", self.flank_leak_height),
            ("oil_drain_area", self.oil_drain_area),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(GasError::Parameter {
                    field: name.into(),
                    detail: format!("{v} must be finite and >= 0"),
                });
            }
        }
        let psi_ok = |field: String, v: f64| {
            if pos(v) && v <= 1.0 {
                Ok(())
            } else {
                Err(GasError::Parameter {
                    field,
                    detail: format!("{v}: a discharge coefficient is in (0, 1]"),
                })
            }
        };
        for i in 0..3 {
            psi_ok(format!("psi_end_gap[{i}]"), self.psi_end_gap[i])?;
            psi_ok(format!("psi_upper_flank[{i}]"), self.psi_upper_flank[i])?;
            psi_ok(format!("psi_lower_flank[{i}]"), self.psi_lower_flank[i])?;
            for (name, v) in [
                ("land_volumes", self.land_volumes[i]),
                ("groove_volumes", self.groove_volumes[i]),
            ] {
                if let Some(v) = v.filter(|&v| !pos(v)) {
                    return Err(bad(format!("{name}[{i}]"), v));
                }
            }
        }
        psi_ok("crevice_psi".into(), self.crevice_psi)?;
        psi_ok("oil_drain_psi".into(), self.oil_drain_psi)?;
        if let Some(a) = self.crevice_area.filter(|&a| !pos(a)) {
            return Err(bad("crevice_area".into(), a));
        }
        if let Some(d) = self.oil_ring_drain {
            if !pos(d.area) {
                return Err(bad("oil_ring_drain.area".into(), d.area));
            }
            psi_ok("oil_ring_drain.psi".into(), d.psi)?;
        }
        let leaks = &self.leaks;
        let named = [
            ("leaks.bore_distortion[0]", leaks.bore_distortion[0]),
            ("leaks.bore_distortion[1]", leaks.bore_distortion[1]),
            ("leaks.reverse_blowby", leaks.reverse_blowby),
        ];
        for (name, o) in named {
            if let Some(o) = o {
                // a leak of zero area is allowed (a calibration's lower bound): the path carries nothing
                if !(o.area.is_finite() && o.area >= 0.0) {
                    return Err(GasError::Parameter {
                        field: format!("{name}.area"),
                        detail: format!("{} m² must be finite and >= 0", o.area),
                    });
                }
                psi_ok(format!("{name}.psi"), o.psi)?;
            }
        }
        Ok(())
    }
}

/// Per-step inputs of the ring-pack gas network. SI: Pa abs, K, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RingPackInputs {
    /// Cylinder (combustion-chamber) pressure, Pa abs.
    pub p_cylinder: f64,
    /// Cylinder gas temperature, K (the temperature of gas flowing out of the cylinder).
    pub t_cylinder: f64,
    /// Crankcase pressure, Pa abs.
    pub p_crankcase: f64,
    /// Crankcase gas temperature, K.
    pub t_crankcase: f64,
    /// Axial position of each ring in its groove, 0 = on the lower flank, 1 = on the upper flank (values
    /// outside [0, 1] are clamped).
    pub lift: [f64; 3],
    /// Running end-gap width of each ring, m (>= 0).
    pub end_gap: [f64; 3],
    /// Gas temperature of each land chamber (top, 2nd, 3rd), K.
    pub t_land: [f64; 3],
    /// Gas temperature of each groove chamber (behind ring 1, 2, 3), K.
    pub t_groove: [f64; 3],
}

impl RingPackInputs {
    /// Inputs with the geometry's nominal end gaps, all rings on their lower flanks, the given cylinder and
    /// crankcase states, and piston temperatures of a heavy-duty diesel at full load (our assumption:
    /// top land / groove 1 250 °C, 2nd 200 °C, 3rd 170 °C).
    pub fn nominal(
        geometry: &RingPackGeometry,
        p_cylinder: f64,
        t_cylinder: f64,
        p_crankcase: f64,
        t_crankcase: f64,
    ) -> Self {
        let t = [523.15, 473.15, 443.15];
        RingPackInputs {
            p_cylinder,
            t_cylinder,
            p_crankcase,
            t_crankcase,
            lift: [0.0; 3],
            end_gap: geometry.end_gap,
            t_land: t,
            t_groove: t,
        }
    }
}

/// Results of one ring-pack step (end-of-step, implicit values). Flows kg/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RingPackStep {
    /// Pressure of every chamber in [`CHAMBER_NAMES`] order, Pa abs (boundaries as given).
    pub pressures: [f64; 8],
    /// Flow into the top land from the combustion chamber (negative = blow-back).
    pub crown_flow: f64,
    /// Flow through each ring's end gap, land above → land below (ring 3: the fixed oil-ring drain when
    /// the geometry has one).
    pub end_gap_flow: [f64; 3],
    /// Flow through each ring's upper flank clearance, land above → groove.
    pub upper_flank_flow: [f64; 3],
    /// Flow through each ring's lower flank clearance, groove → land below.
    pub lower_flank_flow: [f64; 3],
    /// Flow through the oil-ring groove drain, groove 3 → crankcase.
    pub drain_flow: f64,
    /// Flow through each bore-distortion leak, land above → land below ring 1 and ring 2 (0 without the
    /// path).
    pub bore_distortion_flow: [f64; 2],
    /// Flow through the reverse blow-by path, 2nd land → top land (>= 0; 0 without the path).
    pub reverse_blowby_flow: f64,
    /// Blow-by: net flow into the crankcase (signed; negative when the crankcase feeds the pack).
    pub blow_by: f64,
    /// Blow-back: net flow into the combustion chamber (signed; = −crown_flow). Positive during expansion,
    /// when the top land's crevice gas returns to the cylinder, and with reverse blow-by.
    pub blow_back: f64,
    /// Newton iterations of the step.
    pub newton_iterations: usize,
}

impl RingPackStep {
    /// Pressures acting on ring `i` (0 = top ring), Pa abs: (land above, groove behind, land below). The ring
    /// face on an open flank sees the groove pressure, on a seated flank the pressure of its land.
    pub fn ring_pressures(&self, i: usize) -> (f64, f64, f64) {
        let i = i.min(2);
        (
            self.pressures[2 * i + 1],
            self.pressures[2 * i + 2],
            self.pressures[2 * i + 3],
        )
    }
}

/// The three-ring gas network (module doc), stepped with per-step [`RingPackInputs`].
#[derive(Debug, Clone)]
pub struct RingPackGas {
    geometry: RingPackGeometry,
    net: GasNetwork,
    ch: [ChamberId; 8],
    crown: OrificeId,
    gap: [OrificeId; 3],
    upper: [OrificeId; 3],
    lower: [OrificeId; 3],
    drain: OrificeId,
    bore_distortion: [Option<OrificeId>; 2],
    reverse_blowby: Option<OrificeId>,
}

impl RingPackGas {
    /// Build the network; volume chambers start at the crankcase pressure of `initial` and its land/groove
    /// temperatures.
    ///
    /// # Errors
    /// [`GasError::Parameter`] naming the geometry field or input that is out of range.
    pub fn new(geometry: RingPackGeometry, gas: GasProperties, initial: &RingPackInputs) -> Result<Self, GasError> {
        geometry.check()?;
        check_inputs(initial)?;
        let g = &geometry;
        let mut net = GasNetwork::new(gas)?;
        let p0 = initial.p_crankcase;
        let c = net.add_boundary(CHAMBER_NAMES[0], initial.p_cylinder, initial.t_cylinder)?;
        let tl = net.add_chamber(CHAMBER_NAMES[1], g.land_volume(0), p0, initial.t_land[0])?;
        let g1 = net.add_chamber(CHAMBER_NAMES[2], g.groove_volume(0), p0, initial.t_groove[0])?;
        let l2 = net.add_chamber(CHAMBER_NAMES[3], g.land_volume(1), p0, initial.t_land[1])?;
        let g2 = net.add_chamber(CHAMBER_NAMES[4], g.groove_volume(1), p0, initial.t_groove[1])?;
        let l3 = net.add_chamber(CHAMBER_NAMES[5], g.land_volume(2), p0, initial.t_land[2])?;
        let g3 = net.add_chamber(CHAMBER_NAMES[6], g.groove_volume(2), p0, initial.t_groove[2])?;
        let cc = net.add_boundary(CHAMBER_NAMES[7], initial.p_crankcase, initial.t_crankcase)?;
        let ch = [c, tl, g1, l2, g2, l3, g3, cc];
        let crown = net.add_orifice("crown", c, tl, g.crevice_psi, g.crevice_flow_area())?;
        let above = [tl, l2, l3];
        let below = [l2, l3, cc];
        let grooves = [g1, g2, g3];
        let mut gap = [OrificeId(0); 3];
        let mut upper = [OrificeId(0); 3];
        let mut lower = [OrificeId(0); 3];
        for i in 0..3 {
            // the throttles at the ring gap, the top and the bottom of the ring, each with its ψ (thesis 3.4)
            let psi_gap = match (i, g.oil_ring_drain) {
                (2, Some(d)) => d.psi,
                _ => g.psi_end_gap[i],
            };
            gap[i] = net.add_orifice(&format!("gap {}", i + 1), above[i], below[i], psi_gap, 0.0)?;
            upper[i] = net.add_orifice(
                &format!("upper flank {}", i + 1),
                above[i],
                grooves[i],
                g.psi_upper_flank[i],
                0.0,
            )?;
            lower[i] = net.add_orifice(
                &format!("lower flank {}", i + 1),
                grooves[i],
                below[i],
                g.psi_lower_flank[i],
                0.0,
            )?;
        }
        // a given oil-ring drain is the oil ring's whole path to the crankcase: the groove's holes close
        let drain_area = if g.oil_ring_drain.is_some() {
            0.0
        } else {
            g.oil_drain_area
        };
        let drain = net.add_orifice("oil drain", g3, cc, g.oil_drain_psi, drain_area)?;
        // the effect library's paths, after the figure-2.4 orifices so that without them the network (and
        // its floating-point sums) is exactly the one before; fixed areas, set here once
        let mut bore_distortion = [None; 2];
        for (i, leak) in g.leaks.bore_distortion.iter().enumerate() {
            if let Some(o) = leak {
                bore_distortion[i] =
                    Some(net.add_orifice(&format!("bore distortion {}", i + 1), above[i], below[i], o.psi, o.area)?);
            }
        }
        let reverse_blowby = match g.leaks.reverse_blowby {
            Some(o) => Some(net.add_one_way_orifice("reverse blowby", l2, tl, o.psi, o.area)?),
            None => None,
        };
        let mut pack = RingPackGas {
            geometry,
            net,
            ch,
            crown,
            gap,
            upper,
            lower,
            drain,
            bore_distortion,
            reverse_blowby,
        };
        pack.apply(initial)?;
        Ok(pack)
    }

    /// The geometry this network was built from.
    pub fn geometry(&self) -> &RingPackGeometry {
        &self.geometry
    }

    /// The underlying network (chamber masses, orifice names).
    pub fn network(&self) -> &GasNetwork {
        &self.net
    }

    /// The underlying network, mutable for its solver settings ([`GasNetwork::set_tolerance`],
    /// [`GasNetwork::set_max_iterations`]); areas, temperatures and boundaries are overwritten every step.
    pub fn network_mut(&mut self) -> &mut GasNetwork {
        &mut self.net
    }

    /// Take over the volume chambers' pressures of `other` (a network of the same pack with other
    /// coefficients: a warm start), each chamber keeping its own volume and temperature.
    pub fn take_state(&mut self, other: &RingPackGas) {
        for k in [TOP_LAND, groove(0), LAND_2, groove(1), LAND_3, groove(2)] {
            // both networks are valid, so the pressure is positive and the chamber a volume
            let _ = self.net.set_pressure(self.ch[k], other.net.pressure(other.ch[k]));
        }
    }

    /// Current pressures in [`CHAMBER_NAMES`] order, Pa abs.
    pub fn pressures(&self) -> [f64; 8] {
        let mut p = [0.0; 8];
        for (k, id) in self.ch.iter().enumerate() {
            p[k] = self.net.pressure(*id);
        }
        p
    }

    fn apply(&mut self, inp: &RingPackInputs) -> Result<(), GasError> {
        let g = self.geometry;
        self.net
            .set_boundary(self.ch[COMBUSTION], inp.p_cylinder, inp.t_cylinder)?;
        self.net
            .set_boundary(self.ch[CRANKCASE], inp.p_crankcase, inp.t_crankcase)?;
        for i in 0..3 {
            self.net.set_temperature(self.ch[1 + 2 * i], inp.t_land[i])?;
            self.net.set_temperature(self.ch[groove(i)], inp.t_groove[i])?;
            let lift = inp.lift[i].clamp(0.0, 1.0);
            let len = g.flank_length(i);
            let cax = g.groove_axial_clearance[i];
            let gap_area = match (i, g.oil_ring_drain) {
                (2, Some(d)) => d.area,
                _ => inp.end_gap[i] * g.end_gap_height[i],
            };
            self.net.set_area(self.gap[i], gap_area);
            self.net
                .set_area(self.upper[i], len * (g.flank_leak_height + (1.0 - lift) * cax));
            self.net
                .set_area(self.lower[i], len * (g.flank_leak_height + lift * cax));
        }
        Ok(())
    }

    /// Advance by `dt` seconds with these inputs (held over the step; implicit Euler, see
    /// [`GasNetwork::step`]). Should Newton fail (not seen for physical inputs), the step is retried as
    /// 4, 16, then 64 equal sub-steps; the reported flows are then the sub-step averages (dt × flow is
    /// always the mass moved in the step).
    ///
    /// # Errors
    /// [`GasError::Parameter`] for a bad input (named), [`GasError::NoConvergence`] if even 64 sub-steps
    /// fail (the state is then unchanged).
    pub fn step(&mut self, dt: f64, inputs: &RingPackInputs) -> Result<RingPackStep, GasError> {
        check_inputs(inputs)?;
        self.apply(inputs)?;
        let mut out = RingPackStep {
            pressures: [0.0; 8],
            crown_flow: 0.0,
            end_gap_flow: [0.0; 3],
            upper_flank_flow: [0.0; 3],
            lower_flank_flow: [0.0; 3],
            drain_flow: 0.0,
            bore_distortion_flow: [0.0; 2],
            reverse_blowby_flow: 0.0,
            blow_by: 0.0,
            blow_back: 0.0,
            newton_iterations: 0,
        };
        match self.net.step(dt) {
            Ok(()) => {
                self.collect(&mut out, 1.0);
                out.newton_iterations = self.net.last_iterations();
            }
            Err(GasError::NoConvergence { .. }) => {
                // Rare path: snapshot and retry with sub-steps (allocates, by design only here).
                let snapshot = self.net.clone();
                let mut last = None;
                for nsub in [4usize, 16, 64] {
                    self.net = snapshot.clone();
                    out = RingPackStep {
                        newton_iterations: 0,
                        ..out
                    };
                    out.crown_flow = 0.0;
                    out.end_gap_flow = [0.0; 3];
                    out.upper_flank_flow = [0.0; 3];
                    out.lower_flank_flow = [0.0; 3];
                    out.drain_flow = 0.0;
                    out.bore_distortion_flow = [0.0; 2];
                    out.reverse_blowby_flow = 0.0;
                    let mut ok = true;
                    for _ in 0..nsub {
                        if let Err(e) = self.net.step(dt / nsub as f64) {
                            last = Some(e);
                            ok = false;
                            break;
                        }
                        self.collect(&mut out, 1.0 / nsub as f64);
                        out.newton_iterations += self.net.last_iterations();
                    }
                    if ok {
                        last = None;
                        break;
                    }
                }
                if let Some(e) = last {
                    self.net = snapshot;
                    return Err(e);
                }
            }
            Err(e) => return Err(e),
        }
        out.pressures = self.pressures();
        out.blow_back = -out.crown_flow;
        out.blow_by = out.end_gap_flow[2] + out.lower_flank_flow[2] + out.drain_flow;
        Ok(out)
    }

    /// Add `weight` × the network's last-step flows to `out`.
    fn collect(&self, out: &mut RingPackStep, weight: f64) {
        let f = |id: OrificeId| weight * self.net.flow(id);
        out.crown_flow += f(self.crown);
        out.drain_flow += f(self.drain);
        for i in 0..3 {
            out.end_gap_flow[i] += f(self.gap[i]);
            out.upper_flank_flow[i] += f(self.upper[i]);
            out.lower_flank_flow[i] += f(self.lower[i]);
        }
        for (i, id) in self.bore_distortion.iter().enumerate() {
            if let Some(id) = id {
                out.bore_distortion_flow[i] += f(*id);
            }
        }
        if let Some(id) = self.reverse_blowby {
            out.reverse_blowby_flow += f(id);
        }
    }
}

fn check_inputs(inp: &RingPackInputs) -> Result<(), GasError> {
    let pos = |v: f64| v.is_finite() && v > 0.0;
    let bad = |field: String, v: f64, need: &str| GasError::Parameter {
        field,
        detail: format!("{v}: {need}"),
    };
    for (name, v) in [
        ("cylinder pressure", inp.p_cylinder),
        ("cylinder temperature", inp.t_cylinder),
        ("crankcase pressure", inp.p_crankcase),
        ("crankcase temperature", inp.t_crankcase),
    ] {
        if !pos(v) {
            return Err(bad(name.into(), v, "must be finite and > 0 (absolute, SI)"));
        }
    }
    for i in 0..3 {
        if !inp.lift[i].is_finite() {
            return Err(bad(
                format!("ring {} lift", i + 1),
                inp.lift[i],
                "must be finite (0..1)",
            ));
        }
        if !(inp.end_gap[i].is_finite() && inp.end_gap[i] >= 0.0) {
            return Err(bad(
                format!("ring {} end gap", i + 1),
                inp.end_gap[i],
                "must be finite and >= 0 m",
            ));
        }
        if !pos(inp.t_land[i]) || !pos(inp.t_groove[i]) {
            return Err(bad(
                format!("land/groove {} temperature", i + 1),
                inp.t_land[i].min(inp.t_groove[i]),
                "must be > 0 K",
            ));
        }
    }
    Ok(())
}
