//! 2D ring dynamics in the groove: axial motion between the groove flanks (thesis 2.25 mass force, 2.29
//! groove oil squeeze damping, gas and friction forces, unilateral flank contact) and the static twist
//! balance (thesis 2.30–2.31) with pre-twist.
//!
//! Frame and signs (the same as [`crate::physics::ring_cycle`] and the film solver):
//! * axial: `y` is the lift of the ring's lower flank above the groove's lower flank, m, in
//!   `[0, groove_clearance]`; axial forces are **positive upward** (toward the combustion chamber);
//! * the piston acceleration is that of [`crate::physics::kinematics::SliderCrank::acceleration`]
//!   (positive **downward**), so the inertia force on the ring in the piston frame is `+m a` upward
//!   (thesis 2.25 with the frame acceleration);
//! * the section: radial coordinate r outward (toward the liner), z upward; the running face is at
//!   r = D/2, the face coordinate x runs from the face's top edge (x = 0) to its bottom edge (x = b);
//! * twist ξ is a rotation of the section about its centroid, **positive = the bottom edge of the running
//!   face toward the liner** (the "positive twist" of an inner-top-bevel ring: it sits on the inner edge of
//!   the lower flank and the outer edge of the upper flank). The film solver's tilt uses the same sign:
//!   gap h(x) = offset + profile(x) − ξ (x − b/2).
//!
//! Whole-ring forces are N (not per width); per-width film outputs (N/m) are multiplied by the bore
//! circumference π D by the caller.
//!
//! Radial inertia (thesis 2.25 in the radial direction): the ring's radial acceleration is the second
//! time derivative of its film offset, micrometres over milliseconds, i.e. O(1 m/s²); m a_r is O(0.1 N)
//! against radial loads of O(100–10 000 N), so the radial balance stays quasi-static;
//! [`RingGeometry::radial_inertia_per_width`] gives the term for a caller that wants it.

use std::f64::consts::PI;

/// Invalid ring geometry or step input.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum RingDynamicsError {
    /// A geometry or material value is out of its physical range.
    #[error("ring dynamics: {what} = {value} is invalid: {fix}")]
    Geometry {
        /// Field name.
        what: &'static str,
        /// Value given (SI).
        value: f64,
        /// What is allowed.
        fix: &'static str,
    },
}

/// Cross-section, mass, material and groove of one ring (SI units).
///
/// Typical values used by the constructors are for the default heavy-duty engine of physics.md (bore
/// 130 mm); sources are cited on each constructor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RingGeometry {
    /// Bore D (ring running-face diameter when fitted), m.
    pub bore: f64,
    /// Axial height b of the ring (the face length the film solver sees), m.
    pub height: f64,
    /// Radial wall thickness a, m.
    pub width: f64,
    /// Mass of the whole ring m_R, kg (thesis 2.25).
    pub mass: f64,
    /// Young's modulus E of the ring material, Pa (thesis 2.31).
    pub youngs_modulus: f64,
    /// Axial clearance c = groove height − ring height, m: the range of the lift y.
    pub groove_clearance: f64,
    /// Radial groove depth d measured from the bore (liner) to the groove root, m (> width, so the whole
    /// overlap w faces the groove flank); it sets the gas volume behind the ring
    /// ([`RingGeometry::groove_volume_behind`]).
    pub groove_depth: f64,
    /// Radial clearance between the piston land and the liner at this groove, m: the outer part of each
    /// flank of this width faces the land gap, the rest (the overlap w = a − land clearance) faces the
    /// groove flank.
    pub land_clearance: f64,
    /// Pre-twist angle ξ_pre, rad (positive as ξ; thesis 2.30 writes it as the moment K ξ_pre).
    pub pre_twist: f64,
    /// Combined RMS roughness of the ring and groove flanks, m: the squeeze gap is (nominal gap + this),
    /// so a ring can reach the flank in finite time (oil escapes through the roughness valleys).
    pub flank_roughness: f64,
    /// Twist stiffness K_ξ of the whole ring, N m/rad, when given (measured, or from an FE model of a
    /// non-rectangular section); `None`: from E and the rectangular section
    /// ([`RingGeometry::twist_stiffness`]).
    pub twist_stiffness_override: Option<f64>,
}

/// Steel/iron ring mass from the section: m = ρ b a π (D − a).
fn ring_mass(density: f64, bore: f64, height: f64, width: f64) -> f64 {
    density * height * width * PI * (bore - width)
}

impl RingGeometry {
    /// Top compression ring of the default engine (bore 130 mm): height 3.9 mm (physics.md §1); radial wall
    /// 5.0 mm (≈ D/26, the heavy-duty proportion of ISO 6622-2 keystone/rectangular rings as we recall
    /// it); steel/ductile-iron ring, E = 160 GPa and ρ = 7300 kg/m³ (ISO 6621-3 nodular iron class range
    /// 150–170 GPa, as we recall it), mass from the section (≈ 56 g); axial clearance 80 µm and land
    /// clearance 0.5 mm (workshop specifications list 0.03–0.10 mm side clearance for top rings); groove
    /// depth a + 0.6 mm; no pre-twist (rectangular symmetric section); flank roughness 0.5 µm.
    pub fn top_ring() -> Self {
        let (bore, height, width) = (0.130, 3.9e-3, 5.0e-3);
        RingGeometry {
            bore,
            height,
            width,
            mass: ring_mass(7300.0, bore, height, width),
            youngs_modulus: 160e9,
            groove_clearance: 80e-6,
            groove_depth: width + 0.6e-3,
            land_clearance: 0.5e-3,
            pre_twist: 0.0,
            flank_roughness: 0.5e-6,
            twist_stiffness_override: None,
        }
    }

    /// Second (taper-faced, inner-bevel) compression ring: height 2.95 mm (physics.md §1), radial wall
    /// 5.0 mm, grey cast iron E = 110 GPa, ρ = 7200 kg/m³ (ISO 6621-3 grey iron class 85–115 GPa, as we
    /// recall it); axial clearance 60 µm, land clearance 0.3 mm, groove depth a + 0.6 mm; positive
    /// pre-twist 0.3° from the inner bevel (Tian, Proc. IMechE J 216 (2002) discusses static twist of a few
    /// tenths of a degree); flank roughness 0.5 µm.
    pub fn second_ring() -> Self {
        let (bore, height, width) = (0.130, 2.95e-3, 5.0e-3);
        RingGeometry {
            bore,
            height,
            width,
            mass: ring_mass(7200.0, bore, height, width),
            youngs_modulus: 110e9,
            groove_clearance: 60e-6,
            groove_depth: width + 0.6e-3,
            land_clearance: 0.3e-3,
            pre_twist: 0.3f64.to_radians(),
            flank_roughness: 0.5e-6,
            twist_stiffness_override: None,
        }
    }

    /// Two-land oil control ring (one-piece body with spring; the section treated as solid): height 4.0 mm,
    /// radial wall 3.5 mm, body + expander mass from a solid section at ρ = 7200 kg/m³ × 0.8 for the
    /// slots; grey iron E = 110 GPa; axial clearance 40 µm, land clearance 0.3 mm, groove depth a + 0.6 mm;
    /// symmetric section, no pre-twist; flank roughness 0.5 µm. (Values typical of heavy-duty oil rings;
    /// not from a cited table.)
    pub fn oil_ring() -> Self {
        let (bore, height, width) = (0.130, 4.0e-3, 3.5e-3);
        RingGeometry {
            bore,
            height,
            width,
            mass: 0.8 * ring_mass(7200.0, bore, height, width),
            youngs_modulus: 110e9,
            groove_clearance: 40e-6,
            groove_depth: width + 0.6e-3,
            land_clearance: 0.3e-3,
            pre_twist: 0.0,
            flank_roughness: 0.5e-6,
            twist_stiffness_override: None,
        }
    }

    /// Check every field.
    ///
    /// # Errors
    /// [`RingDynamicsError::Geometry`] naming the field and the allowed range.
    pub fn validate(&self) -> Result<(), RingDynamicsError> {
        let chk = |what: &'static str, value: f64, ok: bool, fix: &'static str| {
            if value.is_finite() && ok {
                Ok(())
            } else {
                Err(RingDynamicsError::Geometry { what, value, fix })
            }
        };
        chk("bore", self.bore, self.bore > 0.0, "bore must be > 0 m")?;
        chk("height", self.height, self.height > 0.0, "ring height must be > 0 m")?;
        chk(
            "width",
            self.width,
            self.width > 0.0 && 2.0 * self.width < self.bore,
            "radial wall must be > 0 and < bore/2 (m)",
        )?;
        chk("mass", self.mass, self.mass > 0.0, "ring mass must be > 0 kg")?;
        chk(
            "youngs_modulus",
            self.youngs_modulus,
            self.youngs_modulus > 0.0,
            "E must be > 0 Pa",
        )?;
        chk(
            "groove_clearance",
            self.groove_clearance,
            self.groove_clearance > 0.0,
            "axial clearance must be > 0 m",
        )?;
        chk(
            "land_clearance",
            self.land_clearance,
            self.land_clearance >= 0.0 && self.land_clearance < self.width,
            "land clearance must be in [0, width) m",
        )?;
        chk(
            "groove_depth",
            self.groove_depth,
            self.groove_depth > self.width,
            "groove depth must exceed the radial wall (m)",
        )?;
        chk(
            "pre_twist",
            self.pre_twist,
            self.pre_twist.abs() < 0.2,
            "pre-twist must be |ξ| < 0.2 rad",
        )?;
        chk(
            "flank_roughness",
            self.flank_roughness,
            self.flank_roughness >= 0.0,
            "flank roughness must be >= 0 m",
        )?;
        if let Some(k) = self.twist_stiffness_override {
            chk("twist_stiffness", k, k > 0.0, "twist stiffness must be > 0 N m/rad")?;
        }
        Ok(())
    }

    /// Gas volume behind the ring in its groove, m³: the annulus between the ring's inner face (D/2 − a) and
    /// the groove root (D/2 − d) over the groove height b + c.
    pub fn groove_volume_behind(&self) -> f64 {
        let (ri, rg) = (0.5 * self.bore - self.width, 0.5 * self.bore - self.groove_depth);
        PI * (ri * ri - rg * rg) * (self.height + self.groove_clearance)
    }

    /// Ring mass per unit bore circumference, kg/m: m / (π D).
    pub fn mass_per_width(&self) -> f64 {
        self.mass / (PI * self.bore)
    }

    /// Radial width of each flank overlapping the groove flank, w = a − land clearance, m.
    pub fn flank_overlap(&self) -> f64 {
        self.width - self.land_clearance
    }

    /// Circumferential length of the squeeze film on a flank (at the overlap's mid radius), m.
    pub fn overlap_circumference(&self) -> f64 {
        PI * (self.bore - 2.0 * self.land_clearance - self.flank_overlap())
    }

    /// Radius of the section centroid r_c = D/2 − a/2, m (the reference point of the twist moments).
    pub fn centroid_radius(&self) -> f64 {
        0.5 * (self.bore - self.width)
    }

    /// Twist stiffness of the whole ring K_ξ, N m/rad (the override if set, else): the total distributed
    /// moment per radian of a rigid section rotation, from the hoop-strain energy
    /// U = π E ξ² b³ ln(r_o/r_i) / 12 (ε = −ξ Δz / r), so K_ξ = π E b³ ln(D / (D − 2a)) / 6. Its thin-ring
    /// limit is 2π E I / R_c with I = a b³/12 (Timoshenko, Strength of Materials II, ring twisted by
    /// uniformly distributed couples).
    ///
    /// Thesis 2.31 prints π D E b³ ln(D/(D − 2a)) / (6 (D − a)), i.e. this value times D/(D − a) (1.04 for
    /// the default top ring): it scales the per-centroid-length stiffness by the bore circumference; see
    /// [`Self::twist_stiffness_thesis`]. The moment balance here integrates every force over its own
    /// surface, which is consistent with the energy form.
    pub fn twist_stiffness(&self) -> f64 {
        if let Some(k) = self.twist_stiffness_override {
            return k;
        }
        PI * self.youngs_modulus * self.height.powi(3) * (self.bore / (self.bore - 2.0 * self.width)).ln() / 6.0
    }

    /// Thesis 2.31 exactly as printed: M_elastic = π B E H³ ln(B/(B − 2W)) / (6 (B − W)), N m/rad (B bore,
    /// H ring height, W radial width).
    pub fn twist_stiffness_thesis(&self) -> f64 {
        let (b, h, w) = (self.bore, self.height, self.width);
        PI * b * self.youngs_modulus * h.powi(3) * (b / (b - 2.0 * w)).ln() / (6.0 * (b - w))
    }

    /// Radial mass force per unit bore circumference for a radial ring acceleration `accel` (m/s², outward
    /// positive), N/m: m a / (π D) (thesis 2.25 radial; small, see the module docs).
    pub fn radial_inertia_per_width(&self, accel: f64) -> f64 {
        self.mass * accel / (PI * self.bore)
    }

    /// Integrals over one flank of the pressure field: land pressure `p_land` on the outer annulus
    /// [D/2 − land clearance, D/2], linear from `p_land` (outer) to `p_behind` (inner) over the overlap
    /// [D/2 − a, D/2 − land clearance]. Returns (∫ p dA, ∫ p (r − r_c) dA) in N and N m. Two-point
    /// Gauss–Legendre per piece is exact (the integrands are polynomials of degree ≤ 3 in r).
    fn flank_integrals(&self, p_land: f64, p_behind: f64) -> (f64, f64) {
        let ro = 0.5 * self.bore;
        let rm = ro - self.land_clearance;
        let ri = ro - self.width;
        let rc = self.centroid_radius();
        let g = 0.5 / 3f64.sqrt();
        let mut force = 0.0;
        let mut moment = 0.0;
        let mut piece = |r0: f64, r1: f64, p: &dyn Fn(f64) -> f64| {
            let (m, h) = (0.5 * (r0 + r1), r1 - r0);
            for r in [m - g * h, m + g * h] {
                let da = 2.0 * PI * r * 0.5 * h;
                force += p(r) * da;
                moment += p(r) * (r - rc) * da;
            }
        };
        piece(rm, ro, &|_| p_land);
        let w = rm - ri;
        piece(ri, rm, &|r| p_behind + (p_land - p_behind) * (r - ri) / w);
        (force, moment)
    }

    /// Net axial gas force on the ring, N, positive upward: lower flank minus upper flank (flank pressure
    /// model of [`Self::flank_integrals`]: land pressure over the land-gap annulus, linear land → groove-back
    /// pressure over the overlap, whether the flank touches the groove or not — laminar flow through a
    /// narrow gap or through the contact's roughness drops the pressure linearly; the radial 1/r of that
    /// flow is neglected). The behind pressure enters both flanks alike and cancels.
    pub fn gas_axial_force(&self, p_above: f64, p_below: f64, p_behind: f64) -> f64 {
        self.flank_integrals(p_below, p_behind).0 - self.flank_integrals(p_above, p_behind).0
    }

    /// Squeeze-damping coefficient C, N s/m, of the oil in a closing flank gap of nominal width `gap` (m)
    /// holding an oil layer of `oil_film` m (the oil volume per area on the flank), viscosity `mu` Pa s.
    ///
    /// Thesis 2.29 without sliding (U = 0), over the overlap width w with p = 0 at both edges:
    /// d/dx(h³ dp/dx) = 12 μ dh/dt ⇒ p = 6 μ ḣ x (x − w)/h³ and the load per length ∫p dx = −μ w³ ḣ / h³, so
    /// the force on the ring is −C ẏ with C = μ L w_e³ / h³ (L: overlap circumference). h = gap + flank
    /// roughness. A partly filled gap keeps its oil volume as a band of width w_e = w min(1, oil_film / h)
    /// (continuous at the filling point). The opening gap cavitates and gives no suction (only the closing
    /// gap is passed here). The sliding term 6 μ U ∂h/∂x of 2.29 vanishes: the flanks are parallel and do
    /// not slide on each other (no ring rotation in 2D). Fully flooded, the last micrometres of an
    /// approach are slow (C ∝ h⁻³; the default top ring under 1 kN with μ = 0.01 Pa s needs ~0.5 s to close
    /// from 2 σ_f to σ_f), so an oiled ring rests on the squeeze film a micrometre or so above the flank:
    /// its flank reaction is then 0 and the load is carried by [`AxialStep::damping`] (see
    /// [`AxialStep::flank_support`]).
    pub fn squeeze_coefficient(&self, gap: f64, oil_film: f64, mu: f64) -> f64 {
        self.squeeze_with_slope(gap, oil_film, mu).0
    }

    /// (C, −d ln C / d gap) of [`Self::squeeze_coefficient`]: C ∝ h⁻³ flooded, ∝ h⁻⁶ partly filled,
    /// constant once the nominal gap is closed.
    fn squeeze_with_slope(&self, gap: f64, oil_film: f64, mu: f64) -> (f64, f64) {
        if !(oil_film > 0.0 && mu > 0.0) {
            return (0.0, 0.0);
        }
        let h = gap.max(0.0) + self.flank_roughness;
        if h <= 0.0 {
            return (f64::INFINITY, 0.0);
        }
        let fill = oil_film / h;
        let we = self.flank_overlap() * fill.min(1.0);
        let c = mu * self.overlap_circumference() * we.powi(3) / h.powi(3);
        let n = if gap <= 0.0 {
            0.0
        } else if fill >= 1.0 {
            3.0
        } else {
            6.0
        };
        (c, n / h)
    }
}

/// Forces and conditions of one axial step (values at the end of the step: the step is implicit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxialForces {
    /// Gas pressure above the ring (land above / combustion chamber), Pa.
    pub p_above: f64,
    /// Gas pressure below the ring (land below), Pa.
    pub p_below: f64,
    /// Gas pressure behind the ring in the groove, Pa.
    pub p_behind: f64,
    /// Piston acceleration, m/s², positive downward (as `SliderCrank::acceleration`).
    pub piston_acceleration: f64,
    /// Axial friction force of the liner on the ring, N, positive upward (on the downstroke the liner moves
    /// up relative to the ring, so this is +|F_f|).
    pub friction: f64,
    /// Gravity along the cylinder axis, m/s², positive downward (9.81 for an upright engine, 0 to ignore).
    pub gravity: f64,
    /// Viscosity of the groove oil, Pa s.
    pub mu_oil: f64,
    /// Oil layer on each groove flank, m (volume per area); 0 = dry groove (no squeeze damping).
    pub oil_film: f64,
    /// Any further axial force on the ring, N, positive upward (e.g. a lead's extra effect).
    pub extra: f64,
}

/// Result of one axial step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxialStep {
    /// Lift fraction y / c in [0, 1] (0 = on the lower flank, 1 = on the upper flank).
    pub lift: f64,
    /// Flank reaction at the end of the step, N: > 0 the lower flank pushes the ring up, < 0 the upper
    /// flank pushes it down, 0 floating (the static reaction; an impact's impulse is not included).
    pub flank_reaction: f64,
    /// Squeeze damping force at the end of the step, N, positive upward.
    pub damping: f64,
    /// Force the groove transmits to the ring through a flank, N: `flank_reaction + damping` (> 0 from
    /// below). A ring floating on the squeeze film a micrometre above a flank is carried by the film, not
    /// by contact: pass this to [`TwistLoads::flank_reaction`].
    pub flank_support: f64,
    /// Sum of gas, inertia, friction, gravity and extra forces, N, positive upward.
    pub external: f64,
    /// Whether the ring hit a flank during this step (its velocity was set to zero: inelastic impact).
    pub impact: bool,
}

/// Axial state of a ring in its groove: lift y (m) and velocity v (m/s, upward), integrated by implicit
/// Euler with the flank contact as an exact unilateral constraint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxialState {
    /// The ring and groove.
    pub geometry: RingGeometry,
    /// Lift of the lower flank above the groove's lower flank, m, in [0, c].
    pub y: f64,
    /// Axial velocity relative to the piston, m/s, positive upward.
    pub v: f64,
}

impl AxialState {
    /// A ring at rest on the lower flank.
    ///
    /// # Errors
    /// The geometry's [`RingGeometry::validate`] error.
    pub fn on_lower_flank(geometry: RingGeometry) -> Result<Self, RingDynamicsError> {
        geometry.validate()?;
        Ok(AxialState {
            geometry,
            y: 0.0,
            v: 0.0,
        })
    }

    /// Lift fraction y / c.
    pub fn lift(&self) -> f64 {
        self.y / self.geometry.groove_clearance
    }

    /// Axial gaps (lower, upper) between the ring flanks and the groove flanks, m: (y, c − y), for the
    /// groove-clearance orifices of the gas network.
    pub fn gaps(&self) -> (f64, f64) {
        (self.y, self.geometry.groove_clearance - self.y)
    }

    /// External (non-damping) axial force, N, upward: gas (flank model of
    /// [`RingGeometry::gas_axial_force`]) + inertia m a_piston (2.25 in the piston frame) + friction −
    /// m g + extra.
    pub fn external_force(&self, f: &AxialForces) -> f64 {
        let g = &self.geometry;
        g.gas_axial_force(f.p_above, f.p_below, f.p_behind)
            + g.mass * (f.piston_acceleration - f.gravity)
            + f.friction
            + f.extra
    }

    /// Damping force (N, upward) at lift `y` and velocity `v`: −C v from the closing gap only.
    fn damping(&self, y: f64, v: f64, f: &AxialForces) -> f64 {
        let g = &self.geometry;
        if v > 0.0 {
            -g.squeeze_coefficient(g.groove_clearance - y, f.oil_film, f.mu_oil) * v
        } else if v < 0.0 {
            -g.squeeze_coefficient(y, f.oil_film, f.mu_oil) * v
        } else {
            0.0
        }
    }

    /// Advance by `dt` (s) with the forces `f` and return the lift fraction in [0, 1].
    ///
    /// Scheme: implicit Euler, m (v' − v) = dt (F_ext + F_d(y + dt v', v')), y' = y + dt v'. The residual
    /// is monotone in v' (d/dv' of C(y(v')) v' > 0 for the closing gap), so its root is found by safeguarded
    /// Newton in [0, v + dt F_ext / m] — unconditionally stable however stiff the squeeze term. If y' leaves
    /// [0, c] the ring lands on that flank with v' = 0 (inelastic impact: no bounce-through, no energy
    /// gain). A non-positive or non-finite `dt`, or non-finite forces, leave the state unchanged.
    pub fn step(&mut self, f: &AxialForces, dt: f64) -> f64 {
        self.step_detailed(f, dt).lift
    }

    /// [`Self::step`] with the reaction, damping and impact of the step.
    pub fn step_detailed(&mut self, f: &AxialForces, dt: f64) -> AxialStep {
        let c = self.geometry.groove_clearance;
        let m = self.geometry.mass;
        let fe = self.external_force(f);
        let (y0, v0) = (self.y, self.v);
        let mut impact = false;
        if dt > 0.0 && dt.is_finite() && fe.is_finite() {
            let v_free = v0 + dt * fe / m;
            // residual m (v − v0) − dt (F_ext − C v) and its slope m + dt d(C v)/dv, C at the closing gap
            // of y0 + dt v (d(Cv)/dv = C (1 + n |v| dt / h) > 0: monotone)
            let cl = self.geometry.groove_clearance;
            let res = |v: f64| -> (f64, f64) {
                let gap = if v > 0.0 { cl - y0 - dt * v } else { y0 + dt * v };
                let (cc, slope) = if v == 0.0 {
                    (0.0, 0.0)
                } else {
                    self.geometry.squeeze_with_slope(gap, f.oil_film, f.mu_oil)
                };
                let r = m * (v - v0) - dt * fe + dt * cc * v;
                (r, m + dt * cc * (1.0 + slope * v.abs() * dt))
            };
            // root between 0 and v_free (damping only takes speed away, and has the sign of v)
            let (mut lo, mut hi) = if v_free >= 0.0 { (0.0, v_free) } else { (v_free, 0.0) };
            let v_new = if res(lo).0 >= 0.0 {
                lo
            } else if res(hi).0 <= 0.0 {
                hi
            } else {
                // safeguarded Newton: Newton steps inside the bracket, bisection otherwise
                let mut v = 0.5 * (lo + hi);
                for _ in 0..200 {
                    let (r, d) = res(v);
                    if r < 0.0 {
                        lo = v;
                    } else if r > 0.0 {
                        hi = v;
                    } else {
                        break;
                    }
                    let mut vn = v - r / d;
                    if !(vn > lo && vn < hi) {
                        vn = 0.5 * (lo + hi);
                    }
                    let done = (vn - v).abs() <= 1e-14 * vn.abs() || hi - lo <= 1e-15 * lo.abs().max(hi.abs());
                    v = vn;
                    if done {
                        break;
                    }
                }
                v
            };
            let y_new = y0 + dt * v_new;
            if y_new <= 0.0 {
                impact = v0 != 0.0 || y0 > 0.0;
                self.y = 0.0;
                self.v = 0.0;
            } else if y_new >= c {
                impact = v0 != 0.0 || y0 < c;
                self.y = c;
                self.v = 0.0;
            } else {
                self.y = y_new;
                self.v = v_new;
            }
        }
        let damping = self.damping(self.y, self.v, f);
        let flank_reaction = if self.v == 0.0 && self.y == 0.0 {
            (-fe).max(0.0)
        } else if self.v == 0.0 && self.y == c {
            (-fe).min(0.0)
        } else {
            0.0
        };
        AxialStep {
            lift: self.lift(),
            flank_reaction,
            damping,
            flank_support: flank_reaction + damping,
            external: fe,
            impact,
        }
    }
}

/// Loads of the static twist balance (thesis 2.30). Pressure references do not matter: the gas pressures
/// may be absolute or gauge (a common offset cancels between the two flanks, and the inner face's
/// pressure acts at mid-height), and the face load may be relative to any uniform pressure (e.g. the film
/// solver's p_cav: a uniform pressure over the face acts at its middle, with no moment).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwistLoads {
    /// Gas pressure above the ring, Pa (on the upper flank, model of [`RingGeometry::gas_axial_force`]).
    pub p_above: f64,
    /// Gas pressure below the ring, Pa (on the lower flank).
    pub p_below: f64,
    /// Gas pressure behind the ring, Pa (inner face: radial force at mid-height, no moment; and the inner
    /// part of the flanks).
    pub p_behind: f64,
    /// Film + asperity force of the liner on the running face, N, pushing the ring inward (whole ring:
    /// per-width load × π D), relative to any uniform pressure.
    pub face_load: f64,
    /// Centre of `face_load` from the face's top edge, m (as `FilmOutputs::load_centre`; b/2 if unknown).
    pub face_load_centre: f64,
    /// Axial friction force of the liner on the face, N, positive upward (acts at r = D/2).
    pub friction: f64,
    /// Force through a flank from the axial step, N (> 0 lower flank pushes up, < 0 upper flank pushes
    /// down, 0 floating): [`AxialStep::flank_support`] (contact reaction + squeeze film), treated as acting
    /// anywhere between the overlap's edges.
    pub flank_reaction: f64,
    /// Any further moment about the centroid, N m, positive as ξ.
    pub extra_moment: f64,
}

/// Result of the twist balance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Twist {
    /// Twist angle ξ, rad (positive: bottom edge of the face toward the liner).
    pub angle: f64,
    /// Sum of the applied moments about the centroid without the flank reaction, N m, positive as ξ.
    pub moment: f64,
    /// Moment of the flank reaction, N m.
    pub reaction_moment: f64,
    /// Whether the angle was limited: the ring is held flat (or edge-supported) by the flank it is pressed
    /// on, or a floating ring reached the groove's geometric limit ±c/w.
    pub limited: bool,
}

impl RingGeometry {
    /// Sum of the applied moments about the centroid (N m, positive as ξ), without the flank reaction:
    /// upper flank −∫p (r − r_c) dA, lower flank +∫p (r − r_c) dA, face load W (b/2 − x_c), friction
    /// F_f a/2, plus `extra_moment` (moment of a force (F_r, F_z) at (Δr, Δz): Δr F_z − Δz F_r).
    pub fn twist_moment(&self, l: &TwistLoads) -> f64 {
        let (_, m_up) = self.flank_integrals(l.p_above, l.p_behind);
        let (_, m_low) = self.flank_integrals(l.p_below, l.p_behind);
        let xc = if l.face_load_centre.is_finite() {
            l.face_load_centre
        } else {
            0.5 * self.height
        };
        -m_up + m_low + l.face_load * (0.5 * self.height - xc) + l.friction * 0.5 * self.width + l.extra_moment
    }

    /// Largest twist a ring can take in its groove, rad: both diagonal corners on the flanks, c/w.
    pub fn max_twist(&self) -> f64 {
        self.groove_clearance / self.flank_overlap()
    }

    /// Static twist from thesis 2.30: K_ξ (ξ − ξ_pre) = Σ F_i h_i (K_ξ = [`Self::twist_stiffness`]).
    ///
    /// Flank contact (rigid ring, rigid flat flank): a ring pressed on a flank with reaction N can receive
    /// from it any moment N Δr with Δr between the overlap's edges (−a/2 … a/2 − land clearance about the
    /// centroid). If the moment that holds the ring flat (ξ = 0) is within that range the ring lies flat;
    /// otherwise the reaction sits on the limiting edge and the ring twists by the rest. A floating ring
    /// is limited to |ξ| ≤ c/w (both diagonal corners touching).
    pub fn twist(&self, l: &TwistLoads) -> Twist {
        let k = self.twist_stiffness();
        let m = self.twist_moment(l);
        let xi_free = self.pre_twist + m / k;
        let n = l.flank_reaction;
        if n != 0.0 {
            let d_in = -0.5 * self.width;
            let d_out = 0.5 * self.width - self.land_clearance;
            let (m_lo, m_hi) = if n > 0.0 {
                (n * d_in, n * d_out)
            } else {
                (n * d_out, n * d_in)
            };
            // moment that makes ξ = 0: K (0 − ξ_pre) = M + M_r
            let need = -k * xi_free;
            let mr = need.clamp(m_lo, m_hi);
            return Twist {
                angle: xi_free + mr / k,
                moment: m,
                reaction_moment: mr,
                limited: mr != 0.0,
            };
        }
        let lim = self.max_twist();
        Twist {
            angle: xi_free.clamp(-lim, lim),
            moment: m,
            reaction_moment: 0.0,
            limited: xi_free.abs() > lim,
        }
    }
}

/// Tolerance of the twist solve, rad: 1e-6 rad moves a face edge by b/2 × 1e-6, about 2 nm, far below any
/// film the face runs on.
pub const TWIST_TOLERANCE: f64 = 1e-6;

/// Most film solves of one ring step the twist search takes before it settles for its best trial.
pub const MAX_TWIST_EVALUATIONS: usize = 10;

/// Root search for the static twist ξ of a ring inside one crank step, solved with its film: the residual
/// r(ξ) = ξ − Φ(M(ξ)), where M is the moment the face film and contact exert at the trial twist and Φ the
/// twist balance of [`RingGeometry::twist`] (thesis 2.30) at that moment.
///
/// Twisting the bottom edge toward the liner moves the face load down the face, so M falls as ξ rises, and
/// Φ is non-decreasing in M (slope 1/K_ξ, or 0 while a flank holds the ring flat): r rises with slope ≥ 1,
/// and has one root. Near contact the film's moment changes a hundred times faster than the section's
/// (slope of r ≫ 1), which is why a twist lagged by one step flips between two states. The search takes
/// secant steps with the slope bounded below by 1, kept inside the bracket once it has one (false position
/// otherwise), starting from the slope the ring's last step ended with; trials stay within ±`bound`.
#[derive(Debug, Clone)]
pub struct TwistSearch {
    slope: f64,
    bound: f64,
    /// Largest trial with r < 0 and smallest with r > 0, (ξ, r).
    lo: Option<(f64, f64)>,
    hi: Option<(f64, f64)>,
    last: Option<(f64, f64)>,
    /// Trial with the smallest |r|: (ξ, |r|).
    best: (f64, f64),
    evaluations: usize,
    finishing: bool,
    /// How many trials before the last fell on its side (r < 0 or not) in a row.
    same_side: usize,
    /// The last trial whose film failed, and how many did.
    failed_at: Option<f64>,
    failures: usize,
    bracket_closed: bool,
}

impl TwistSearch {
    /// A search whose first step uses `slope` (dr/dξ, at least 1; e.g. the last step's [`Self::slope`]),
    /// with trials limited to |ξ| ≤ `bound` rad (e.g. [`RingGeometry::max_twist`]).
    pub fn new(slope: f64, bound: f64) -> Self {
        TwistSearch {
            slope: if slope.is_finite() { slope.max(1.0) } else { 1.0 },
            bound: bound.abs(),
            lo: None,
            hi: None,
            last: None,
            best: (0.0, f64::INFINITY),
            evaluations: 0,
            finishing: false,
            same_side: 0,
            failed_at: None,
            failures: 0,
            bracket_closed: false,
        }
    }

    /// Trials recorded so far.
    pub fn evaluations(&self) -> usize {
        self.evaluations
    }

    /// The latest secant slope of the residual (≥ 1).
    pub fn slope(&self) -> f64 {
        self.slope
    }

    /// Record the residual `r` (rad) of the trial twist `xi` (rad) just evaluated. Returns the next trial,
    /// or None when `xi` is accepted: |r| ≤ [`TWIST_TOLERANCE`], the bracket is narrower than that, or the
    /// trials are used up (then the best trial is returned once more as the last one to evaluate, unless it
    /// is `xi`).
    pub fn next(&mut self, xi: f64, r: f64) -> Option<f64> {
        self.evaluations += 1;
        if self.finishing || !r.is_finite() {
            return None;
        }
        if r.abs() < self.best.1 {
            self.best = (xi, r.abs());
        }
        if r.abs() <= TWIST_TOLERANCE {
            return None;
        }
        if let Some((x0, r0)) = self.last {
            let s = (r - r0) / (xi - x0);
            if s.is_finite() && s >= 1.0 {
                self.slope = s;
            }
        }
        let last_side = self.last.map(|(_, r0)| r0 < 0.0);
        self.last = Some((xi, r));
        // the bracket; a side kept twice in a row has its residual halved for the false position (Illinois:
        // a convex residual would otherwise leave one end fixed and crawl)
        let side = r < 0.0;
        if side {
            if self.lo.is_none_or(|(x, _)| xi > x) {
                self.lo = Some((xi, r));
            }
        } else if self.hi.is_none_or(|(x, _)| xi < x) {
            self.hi = Some((xi, r));
        }
        if last_side == Some(side) {
            self.same_side += 1;
            let other = if side { &mut self.hi } else { &mut self.lo };
            if let Some((_, ro)) = other {
                *ro *= 0.5;
            }
        } else {
            self.same_side = 0;
        }
        let mut x = (xi - r / self.slope).clamp(-self.bound, self.bound);
        // never at or past a twist whose film failed: halfway to it
        if let Some(xf) = self.failed_at {
            if (x - xi) * (xf - xi) > 0.0 && (x - xi).abs() >= 0.5 * (xf - xi).abs() {
                x = 0.5 * (xi + xf);
            }
        }
        if let (Some((xl, rl)), Some((xh, rh))) = (self.lo, self.hi) {
            if xh - xl <= TWIST_TOLERANCE {
                self.bracket_closed = true;
                return self.finish(xi);
            }
            // the secant step while it stays inside and the bracket shrinks from both sides; false position
            // after one end moved twice, bisection after three times
            if !(x > xl && x < xh) || self.same_side >= 1 {
                x = xl - rl * (xh - xl) / (rh - rl);
                if !(x > xl && x < xh) || self.same_side >= 2 {
                    x = 0.5 * (xl + xh);
                }
            }
        }
        if self.evaluations >= MAX_TWIST_EVALUATIONS || x == xi {
            return self.finish(xi);
        }
        Some(x)
    }

    /// Record that the film could not be solved at the trial `xi` (rad). Returns the next trial: halfway back
    /// to the best trial so far (to 0, the square face, before any trial succeeded), or None when the trials
    /// are used up or there is nowhere to go back to. Later trials stay short of `xi`.
    pub fn failed(&mut self, xi: f64) -> Option<f64> {
        self.evaluations += 1;
        self.failures += 1;
        self.failed_at = Some(xi);
        let anchor = if self.best.1.is_finite() { self.best.0 } else { 0.0 };
        if self.finishing || self.evaluations >= MAX_TWIST_EVALUATIONS || (xi - anchor).abs() <= TWIST_TOLERANCE {
            return if self.best.1.is_finite() && !self.finishing {
                self.finish(xi)
            } else {
                None
            };
        }
        Some(0.5 * (xi + anchor))
    }

    /// Trials whose film failed.
    pub fn failures(&self) -> usize {
        self.failures
    }

    /// Whether the accepted twist balances the face moment (|r| ≤ [`TWIST_TOLERANCE`] or the bracket closed),
    /// rather than being the best of the trials allowed.
    pub fn balanced(&self) -> bool {
        self.best.1 <= TWIST_TOLERANCE || self.bracket_closed
    }

    fn finish(&mut self, xi: f64) -> Option<f64> {
        self.finishing = true;
        (self.best.0 != xi).then_some(self.best.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::kinematics::SliderCrank;

    fn quiet(p: f64) -> AxialForces {
        AxialForces {
            p_above: p,
            p_below: p,
            p_behind: p,
            piston_acceleration: 0.0,
            friction: 0.0,
            gravity: 0.0,
            mu_oil: 0.0,
            oil_film: 0.0,
            extra: 0.0,
        }
    }

    /// Hand integration of the flank model: effective area of (p_below - p_above) in the net upward force,
    /// π (R² − r_m²) + (2π/w) [(r_m³ − r_i³)/3 − r_i (r_m² − r_i²)/2].
    fn effective_area(g: &RingGeometry) -> f64 {
        let ro = g.bore / 2.0;
        let rm = ro - g.land_clearance;
        let ri = ro - g.width;
        let w = rm - ri;
        PI * (ro * ro - rm * rm) + 2.0 * PI / w * ((rm.powi(3) - ri.powi(3)) / 3.0 - ri * (rm * rm - ri * ri) / 2.0)
    }

    #[test]
    fn gas_force_matches_hand_integral_and_behind_cancels() {
        let g = RingGeometry::top_ring();
        let a = effective_area(&g);
        for pb in [1e5, 3e6, 1e7] {
            let f = g.gas_axial_force(8e6, 2e6, pb);
            // exact Gauss quadrature of a polynomial: rounding only
            assert!((f - (2e6 - 8e6) * a).abs() < 1e-12 * 6e6 * a, "{f} vs {}", -6e6 * a);
        }
        // a is between the outer-annulus-only area and the full flank area
        let ro = g.bore / 2.0;
        assert!(a > PI * (ro * ro - (ro - g.land_clearance).powi(2)));
        assert!(a < PI * (ro * ro - (ro - g.width).powi(2)));
    }

    /// Lift starts at the first step whose end-of-step net force is upward; after it y = k (t − t_l)³ / 6.
    fn ramp_run(dt: f64, damped: bool) -> (f64, f64) {
        let mut g = RingGeometry::top_ring();
        g.groove_clearance = 1.0; // no flank in reach
        let mut s = AxialState::on_lower_flank(g).unwrap();
        let dp = 1.0e5; // 1 bar more above than below
        let f_gas = -dp * effective_area(&g);
        // a(t) = a0 + k t with m a crossing -f_gas at t_l
        let k = 2.0e6; // m/s³
        let t_l = 1.234567e-3;
        let a_star = -f_gas / g.mass;
        let a0 = a_star - k * t_l;
        let mut t = 0.0;
        let mut t_first = f64::NAN;
        let t_end = 3e-3;
        while t < t_end - 1e-15 {
            t += dt;
            let mut f = quiet(1e5);
            f.p_above = 1e5 + dp;
            f.piston_acceleration = a0 + k * t;
            if damped {
                f.mu_oil = 0.01;
                f.oil_film = 1.0;
            }
            s.step(&f, dt);
            if s.y > 0.0 && t_first.is_nan() {
                t_first = t;
            }
            if t <= t_l {
                assert_eq!(s.y, 0.0, "lifted at {t} before {t_l}");
            }
        }
        // first step whose end is after t_l
        let expect = (t_l / dt).ceil() * dt;
        assert!((t_first - expect).abs() < 1e-9 * dt, "first lift {t_first} vs {expect}");
        let exact = k * (t_end - t_l).powi(3) / 6.0;
        (s.y, exact)
    }

    #[test]
    fn lift_starts_when_net_force_changes_sign() {
        let (y1, ex) = ramp_run(1e-5, false);
        let (y2, _) = ramp_run(0.5e-5, false);
        let (e1, e2) = ((y1 - ex).abs() / ex, (y2 - ex).abs() / ex);
        // implicit Euler is first order: halving dt halves the error (±20 % for the start offset)
        assert!(e2 < 0.6 * e1 && e2 > 0.4 * e1, "errors {e1} {e2}");
        assert!(e2 < 0.02, "{e2}");
        // with groove oil the lift starts at the same step (opening gap cavitates: no suction)
        ramp_run(1e-5, true);
    }

    /// Quasi-static squeeze of the flank gap under a constant load F. Flooded: F = μ L w³ (−ḣ)/h³ gives
    /// h^-2 = h0^-2 + 2 F t / (μ L w³). Partly filled (oil layer h_o < h: band w h_o / h):
    /// F = μ L w³ h_o³ (−ḣ)/h⁶ gives h^-5 = h0^-5 + 5 F t / (μ L w³ h_o³).
    fn squeeze_run(dt: f64, oil_film: f64, t_end: f64) -> (f64, f64) {
        let mut g = RingGeometry::top_ring();
        g.mass = 1e-6; // inertia time m/C ~ 1e-11 s: the quasi-static closed form holds
        g.flank_roughness = 0.0;
        let mut s = AxialState::on_lower_flank(g).unwrap();
        let h0 = 20e-6;
        s.y = h0;
        let force = 100.0;
        let mu = 0.01;
        let mut f = quiet(1e5);
        f.extra = -force;
        f.mu_oil = mu;
        f.oil_film = oil_film;
        let n = (t_end / dt).round() as usize;
        for _ in 0..n {
            let st = s.step_detailed(&f, dt);
            // quasi-static: the squeeze film carries the load (m Δv/dt of 1e-6 kg stays below 1 % of F, the
            // first step of the fast partly-filled case being the largest)
            assert!((st.flank_support - force).abs() < 1e-2 * force, "{}", st.flank_support);
            assert_eq!(st.flank_reaction, 0.0);
        }
        assert_eq!(s.gaps().0, s.y);
        let w = g.flank_overlap();
        let l = g.overlap_circumference();
        let exact = if oil_film >= h0 {
            (h0.powi(-2) + 2.0 * force * t_end / (mu * l * w.powi(3))).powf(-0.5)
        } else {
            (h0.powi(-5) + 5.0 * force * t_end / (mu * l * w.powi(3) * oil_film.powi(3))).powf(-0.2)
        };
        assert!(
            exact > (if oil_film < h0 { oil_film } else { 0.0 }) && exact < 0.5 * h0,
            "the case squeezes well: {exact}"
        );
        (s.y, exact)
    }

    #[test]
    fn squeeze_approach_matches_closed_form() {
        // flooded (20 -> ~5 um in 60 ms) and partly filled (2 um oil layer, 20 -> ~5 um in 1.8 ms)
        for (oil, t_end, dt) in [(1.0, 0.06, 2e-4), (2e-6, 1.8e-3, 6e-6)] {
            let (y1, ex) = squeeze_run(dt, oil, t_end);
            let (y2, _) = squeeze_run(dt / 2.0, oil, t_end);
            let (y3, _) = squeeze_run(dt / 4.0, oil, t_end);
            let e = |y: f64| (y - ex).abs() / ex;
            eprintln!(
                "squeeze, oil {oil} m: rel. errors {:.2e} {:.2e} {:.2e}, Richardson {:.1e}",
                e(y1),
                e(y2),
                e(y3),
                e(2.0 * y3 - y2)
            );
            // first order: each halving about halves the error
            assert!(
                e(y2) < 0.6 * e(y1) && e(y3) < 0.6 * e(y2),
                "{} {} {}",
                e(y1),
                e(y2),
                e(y3)
            );
            // Richardson extrapolation of the two finest removes the O(dt) term
            let rich = 2.0 * y3 - y2;
            assert!(
                (rich - ex).abs() / ex < 1e-4,
                "oil {oil}: {rich} vs {ex} ({} {} {})",
                e(y1),
                e(y2),
                e(y3)
            );
        }
    }

    #[test]
    fn strong_gas_load_keeps_ring_on_lower_flank() {
        let g = RingGeometry::top_ring();
        let crank = SliderCrank::new(0.08, 0.255, 0.0, 2200.0 * PI / 30.0).unwrap();
        let mut s = AxialState::on_lower_flank(g).unwrap();
        let dt_deg = 0.25f64;
        let dt = dt_deg.to_radians() / crank.omega;
        for i in 0..(720.0 / dt_deg) as usize {
            let phi = (i as f64 * dt_deg).to_radians();
            let v = crank.velocity(phi);
            let mut f = quiet(1e5);
            // 10 bar net downward gas load: ~1800 N against m a_max ≈ 0.056 kg × 5600 m/s² ≈ 310 N
            f.p_above = 11e5;
            f.piston_acceleration = crank.acceleration(phi);
            f.friction = 100.0 * v.signum();
            f.gravity = 9.81;
            f.mu_oil = 0.01;
            f.oil_film = 5e-6;
            let st = s.step_detailed(&f, dt);
            assert_eq!((s.y, s.v), (0.0, 0.0), "moved at {phi}");
            assert!(st.flank_reaction > 0.0 && (st.flank_reaction + st.external).abs() < 1e-9 * st.flank_reaction);
        }
    }

    #[test]
    fn impact_no_penetration_no_energy_gain() {
        let g = RingGeometry::top_ring();
        let c = g.groove_clearance;
        let force = 50.0;
        let dt = 1e-6;
        let t_hit = (2.0 * g.mass * c / force).sqrt();
        let mut s = AxialState::on_lower_flank(g).unwrap();
        let mut f = quiet(1e5);
        f.extra = force;
        let mut t = 0.0;
        let mut hit = f64::NAN;
        for _ in 0..20000 {
            t += dt;
            let st = s.step_detailed(&f, dt);
            assert!(s.y >= 0.0 && s.y <= c);
            // kinetic energy never exceeds the work of the force (implicit Euler only dissipates)
            assert!(0.5 * g.mass * s.v * s.v <= force * s.y * (1.0 + 1e-12));
            if st.impact {
                hit = t;
            }
        }
        assert!((hit - t_hit).abs() <= 1.5 * dt, "hit {hit} vs {t_hit}");
        assert_eq!((s.y, s.v), (c, 0.0));
        // reversed load (dry groove): lands on the lower flank at the same closed-form time, no bounce-through
        f.extra = -force;
        let mut landed = f64::NAN;
        t = 0.0;
        for _ in 0..20000 {
            t += dt;
            let st = s.step_detailed(&f, dt);
            assert!(s.y >= 0.0 && s.y <= c);
            assert!(0.5 * g.mass * s.v * s.v <= force * (c - s.y) * (1.0 + 1e-12));
            if st.impact {
                landed = t;
                assert_eq!(s.y, 0.0);
            }
            if landed.is_finite() {
                assert_eq!((s.y, s.v), (0.0, 0.0));
                assert!((st.flank_reaction - force).abs() < 1e-12 * force);
            }
        }
        assert!((landed - t_hit).abs() <= 1.5 * dt, "landed {landed} vs {t_hit}");
    }

    fn no_loads(p: f64) -> TwistLoads {
        TwistLoads {
            p_above: p,
            p_below: p,
            p_behind: p,
            face_load: 0.0,
            face_load_centre: f64::NAN,
            friction: 0.0,
            flank_reaction: 0.0,
            extra_moment: 0.0,
        }
    }

    #[test]
    fn twist_stiffness_limits() {
        let g = RingGeometry::top_ring();
        // thesis 2.31 differs by exactly D / (D − a)
        let r = g.twist_stiffness_thesis() / g.twist_stiffness();
        assert!((r - g.bore / (g.bore - g.width)).abs() < 1e-14);
        // thin-ring limit 2π E I / R_c (I = a b³/12): relative error O((a/2R)²)
        let mut thin = g;
        thin.width = 0.1e-3;
        let rc = thin.centroid_radius();
        let k_thin = 2.0 * PI * thin.youngs_modulus * thin.width * thin.height.powi(3) / 12.0 / rc;
        let e = (thin.twist_stiffness() - k_thin).abs() / k_thin;
        assert!(e < (thin.width / (2.0 * rc)).powi(2), "{e}");
    }

    #[test]
    fn twist_couple_symmetry_and_signs() {
        let g = RingGeometry::second_ring();
        let k = g.twist_stiffness();
        // symmetric loads: pre-twist only (uniform pressure of any level, centred face load)
        for p in [1e5, 5e6] {
            let mut l = no_loads(p);
            l.p_behind = 3.0 * p;
            l.face_load = 800.0;
            l.face_load_centre = g.height / 2.0;
            let t = g.twist(&l);
            assert!((t.angle - g.pre_twist).abs() < 1e-12, "{}", t.angle);
        }
        // a pure couple M: ξ = ξ_pre + M / K
        let mut l = no_loads(1e5);
        l.extra_moment = 0.5;
        assert!((g.twist(&l).angle - (g.pre_twist + 0.5 / k)).abs() < 1e-15);
        // face load above the middle pushes the top in: bottom edge toward the liner, ξ up by W (b/2 − x_c)/K
        let mut l = no_loads(1e5);
        l.face_load = 1000.0;
        l.face_load_centre = 0.3 * g.height;
        let d = g.twist(&l).angle - g.pre_twist;
        assert!((d - 1000.0 * 0.2 * g.height / k).abs() < 1e-15 && d > 0.0);
        // upward friction on the face lifts the outer side: positive, F a/2 / K
        let mut l = no_loads(1e5);
        l.friction = 200.0;
        let d = g.twist(&l).angle - g.pre_twist;
        assert!((d - 200.0 * g.width / 2.0 / k).abs() < 1e-15 && d > 0.0);
    }

    #[test]
    fn twist_does_not_depend_on_pressure_references() {
        let g = RingGeometry::top_ring();
        let (w_g, x_g) = (900.0, 0.35 * g.height);
        let mut l = no_loads(0.0);
        l.p_above = 80e5;
        l.p_below = 20e5;
        l.p_behind = 70e5;
        l.face_load = w_g;
        l.face_load_centre = x_g;
        l.friction = -40.0;
        let t0 = g.twist(&l).angle;
        // gauge -> absolute gas pressures, and the face load relative to p_ref -> absolute
        let p_ref = 20e5;
        let extra = p_ref * g.height * PI * g.bore;
        let mut m = l;
        m.p_above += 1e5;
        m.p_below += 1e5;
        m.p_behind += 1e5;
        m.face_load = w_g + extra;
        m.face_load_centre = (w_g * x_g + extra * g.height / 2.0) / (w_g + extra);
        let t1 = g.twist(&m).angle;
        // rounding of moments ~ 1e5 Pa × mm² levers against a net ~ 1 N m
        assert!((t1 - t0).abs() < 1e-9 * t0.abs().max(1e-3), "{t0} vs {t1}");
        assert!(t0 != g.pre_twist);
    }

    #[test]
    fn twist_gas_moment_matches_hand_integral() {
        // p_above = p_behind on the upper flank (uniform), p_below outside rising linearly to p_behind inside
        // on the lower flank: M = ∫ (p_low − p_up)(r − r_c) 2π r dr, by hand for the linear part.
        let g = RingGeometry::top_ring();
        let (pa, pb) = (5e6, 1e6);
        let mut l = no_loads(pa);
        l.p_below = pb;
        let ro = g.bore / 2.0;
        let rm = ro - g.land_clearance;
        let ri = ro - g.width;
        let rc = g.centroid_radius();
        let w = rm - ri;
        // outer annulus: (pb − pa) ∫ (r − rc) 2π r dr
        let i1 = |r0: f64, r1: f64| 2.0 * PI * ((r1.powi(3) - r0.powi(3)) / 3.0 - rc * (r1 * r1 - r0 * r0) / 2.0);
        // overlap deficit (pb − pa)(r − ri)/w: ∫ (r − ri)(r − rc) r dr
        //   = ∫ [r³ − (ri + rc) r² + ri rc r] dr
        let i2 = 2.0 * PI / w
            * ((rm.powi(4) - ri.powi(4)) / 4.0 - (ri + rc) * (rm.powi(3) - ri.powi(3)) / 3.0
                + ri * rc * (rm * rm - ri * ri) / 2.0);
        let m = (pb - pa) * (i1(rm, ro) + i2);
        let got = g.twist_moment(&l);
        assert!((got - m).abs() < 1e-9 * m.abs(), "{got} vs {m}");
        // more pressure above than below: the lower flank's deficit is on its outer part, so the outer side
        // goes down (negative twist)
        assert!(m < 0.0);
    }

    #[test]
    fn flank_contact_holds_ring_flat_or_on_an_edge() {
        let g = RingGeometry::second_ring();
        let k = g.twist_stiffness();
        let mut l = no_loads(1e5);
        // pressed hard on the lower flank: the spread reaction can supply K ξ_pre, the ring lies flat
        l.flank_reaction = 2000.0;
        let t = g.twist(&l);
        assert!(t.angle.abs() < 1e-15 && t.limited, "{t:?}");
        // a light reaction: on the inner edge (Δr = −a/2), twist reduced by N a/2 / K
        l.flank_reaction = 1.0;
        let t = g.twist(&l);
        let expect = g.pre_twist - 1.0 * g.width / 2.0 / k;
        assert!((t.angle - expect).abs() < 1e-15 && t.angle > 0.0, "{t:?}");
        // on the upper flank the reaction acts at the overlap's outer edge
        l.flank_reaction = -1.0;
        let t = g.twist(&l);
        let expect = g.pre_twist - 1.0 * (g.width / 2.0 - g.land_clearance) / k;
        assert!((t.angle - expect).abs() < 1e-15, "{t:?}");
        // floating: limited to c / w
        let mut l = no_loads(1e5);
        l.extra_moment = 1e4;
        let t = g.twist(&l);
        assert!(t.limited && (t.angle - g.groove_clearance / g.flank_overlap()).abs() < 1e-15);
    }

    #[test]
    fn defaults_are_valid_and_plausible() {
        for (g, b) in [
            (RingGeometry::top_ring(), 3.9e-3),
            (RingGeometry::second_ring(), 2.95e-3),
            (RingGeometry::oil_ring(), 4.0e-3),
        ] {
            g.validate().unwrap();
            assert_eq!(g.height, b);
            // heavy-duty ring masses are tens of grams
            assert!(g.mass > 0.02 && g.mass < 0.1, "{}", g.mass);
        }
        let mut g = RingGeometry::top_ring();
        // groove volume behind: 2π r_mid Δr (b + c), exact for an annulus at its mid radius
        let vb = 2.0 * PI * (g.bore / 2.0 - g.width - 0.3e-3) * 0.6e-3 * (g.height + g.groove_clearance);
        assert!(
            (g.groove_volume_behind() - vb).abs() < 1e-12 * vb,
            "{} vs {vb}",
            g.groove_volume_behind()
        );
        g.twist_stiffness_override = Some(123.0);
        assert_eq!(g.twist_stiffness(), 123.0);
        g.twist_stiffness_override = Some(-1.0);
        assert!(g.validate().is_err());
        let mut g = RingGeometry::top_ring();
        g.groove_depth = g.width;
        assert!(matches!(
            g.validate(),
            Err(RingDynamicsError::Geometry {
                what: "groove_depth",
                ..
            })
        ));
    }

    /// Run a twist search on `r` from `x0` with slope memory `s0`: (accepted twist, evaluations).
    fn search(r: impl Fn(f64) -> f64, x0: f64, s0: f64, bound: f64) -> (f64, usize) {
        let mut s = TwistSearch::new(s0, bound);
        let mut x = x0;
        while let Some(next) = s.next(x, r(x)) {
            x = next;
        }
        (x, s.evaluations())
    }

    /// The twist residual ξ − Φ(M(ξ)) of a flank-held ring: the face moment M falls linearly with the twist
    /// (film stiffness `c`, N m/rad, far above the section's K), the flank gives any moment in [−cap, cap],
    /// so the ring lies flat while |M| ≤ cap and twists by the excess over K beyond (thesis 2.30 with the
    /// flank rule of [`RingGeometry::twist`]). Roots in closed form below.
    fn flank_held(c: f64, m0: f64, cap: f64, k: f64) -> impl Fn(f64) -> f64 {
        move |xi: f64| {
            let m = m0 - c * xi;
            let phi = if m.abs() <= cap {
                0.0
            } else {
                (m - cap * m.signum()) / k
            };
            xi - phi
        }
    }

    #[test]
    fn twist_search_finds_the_flank_held_and_the_twisted_root() {
        // K = 200 N m/rad, film 15 K, M(0) = 6 N m, flank cap 1 N m: ξ = (6 − 1 − 3000 ξ)/200, ξ = 5/3200
        let (x, n) = search(flank_held(3000.0, 6.0, 1.0, 200.0), 0.0, 1.0, 0.02);
        assert!((x - 5.0 / 3200.0).abs() <= TWIST_TOLERANCE, "{x} after {n}");
        assert!(n <= 6, "{n} evaluations");
        // a cap above the moment holds the ring flat: exactly 0 from a start on either side
        for x0 in [-1e-3, 0.0, 2e-3] {
            let (x, n) = search(flank_held(3000.0, 6.0, 7.0, 200.0), x0, 16.0, 0.02);
            assert!(x.abs() <= TWIST_TOLERANCE, "{x} from {x0} after {n}");
        }
        // the slope the last step ended with makes the next, nearby root a one-step search
        let mut s = TwistSearch::new(1.0, 0.02);
        let r = flank_held(3000.0, 6.0, 1.0, 200.0);
        let mut x = 0.0;
        while let Some(next) = s.next(x, r(x)) {
            x = next;
        }
        let (_, n) = search(flank_held(3000.0, 6.2, 1.0, 200.0), x, s.slope(), 0.02);
        assert!(n <= 2, "{n} evaluations with the remembered slope {}", s.slope());
    }

    #[test]
    fn twist_search_on_a_stiff_nonlinear_film_and_at_the_bound() {
        // a film moment that stiffens exponentially toward the edge (contact): r = ξ − (M0 e^{−ξ/ξ0} − M1)/K;
        // reference root by bisection on the same function
        let r = |xi: f64| xi - (8.0 * (-xi / 2e-4).exp() - 2.0) / 200.0;
        let (mut lo, mut hi) = (-0.02, 0.02);
        for _ in 0..200 {
            let m = 0.5 * (lo + hi);
            if r(m) < 0.0 {
                lo = m;
            } else {
                hi = m;
            }
        }
        let (x, n) = search(r, 0.0, 1.0, 0.02);
        assert!((x - lo).abs() <= 2.0 * TWIST_TOLERANCE, "{x} vs {lo} after {n}");
        assert!(n <= MAX_TWIST_EVALUATIONS);
        // a root beyond the groove's limit: the search ends on the limit
        let (x, _) = search(|xi: f64| xi - 0.05, 0.0, 1.0, 0.02);
        assert_eq!(x, 0.02);
    }

    /// A film that cannot be solved beyond ξ = 1 mrad (None): the search backs off from a failed trial,
    /// finds a root short of the failure, and ends unbalanced on its best trial when the root lies beyond.
    #[test]
    fn twist_search_backs_off_from_a_failed_film() {
        let run = |root: f64, x0: f64| {
            let r = |xi: f64| (xi <= 1e-3).then(|| 50.0 * (xi - root));
            let mut s = TwistSearch::new(1.0, 0.02);
            let mut x = x0;
            loop {
                let next = match r(x) {
                    Some(v) => s.next(x, v),
                    None => s.failed(x),
                };
                match next {
                    Some(n) => x = n,
                    None => break,
                }
            }
            assert!(x <= 1e-3, "accepted a failed twist {x}");
            (x, s.balanced(), s.failures())
        };
        // first trial fails; the root at 0.5 mrad is then found from the square face
        let (x, balanced, failures) = run(5e-4, 3e-3);
        assert!(
            (x - 5e-4).abs() <= TWIST_TOLERANCE && balanced && failures >= 1,
            "{x} {balanced} {failures}"
        );
        // the root at 2 mrad is out of the film's reach: the best trial stands, flagged unbalanced
        let (x, balanced, _) = run(2e-3, 0.0);
        assert!(!balanced && x > 5e-4, "{x} {balanced}");
    }
}
