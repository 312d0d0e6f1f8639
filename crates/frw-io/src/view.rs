//! The 3-D view of a run, in Foxglove's official message types (the `foxglove` crate's
//! `FrameTransforms` and `SceneUpdate`, the same schemas its app is built on).
//!
//! World frame: x along the course, y to the left, z up (m). Frames:
//! - `hull`: at the hull's centre of mass, `VIEW_WHEEL_RADIUS + VIEW_HULL_HEIGHT +
//!   body_z` above the datum, rotated about +y by −θ (nose-up pitch θ is a negative
//!   rotation about +y);
//! - `wheel_i`: at station i's wheel centre, `VIEW_WHEEL_RADIUS + wheel_z_i` up,
//!   spinning about its axle (+y) by x/r, the angle a wheel of radius r rolls through
//!   over the distance x travelled (rate v/r).
//!
//! Topics:
//! - `/tf`: the frames, at most [`TF_RATE`];
//! - `/track`: the track belt as a closed line strip in `world`, at the same rate: under
//!   each wheel, around the idler at the front and the sprocket at the rear, and back
//!   along the top;
//! - `/scene`: the hull box, the wheels (cylinders with spokes, locked to their frames)
//!   and the road's profile as a line strip from [`ROAD_BEHIND`] behind the hull to
//!   [`ROAD_AHEAD`] ahead of it. It is sent with the first sample and again only when
//!   the hull has come within [`ROAD_MARGIN`] of the strip's far end, so a viewer that
//!   seeks shows the last one, which holds everything.

use std::f64::consts::{FRAC_1_SQRT_2, PI};
use std::sync::Arc;

use foxglove::schemas::{
    Color, CubePrimitive, CylinderPrimitive, Duration, FrameTransform, FrameTransforms,
    LinePrimitive, Point3, Pose, Quaternion, SceneEntity, SceneUpdate, Timestamp, Vector3,
    line_primitive,
};
use frw_core::channels::Sample;
use frw_core::road::Profile;
use frw_core::vehicle::STATIONS;

/// Drawn road-wheel radius (m).
pub const VIEW_WHEEL_RADIUS: f64 = 0.32;
/// Height of the hull's centre above the wheel centres at rest (m).
pub const VIEW_HULL_HEIGHT: f64 = 0.7;
/// Highest rate of `/tf` and `/track` (Hz).
pub const TF_RATE: f64 = 25.0;
/// Road strip behind the hull's centre (m).
pub const ROAD_BEHIND: f64 = 10.0;
/// Road strip ahead of the hull's centre (m).
pub const ROAD_AHEAD: f64 = 40.0;
/// The strip is re-sent when the hull's centre comes this close to its far end (m).
pub const ROAD_MARGIN: f64 = 20.0;
/// Spacing of the road strip's points (m).
const ROAD_STEP: f64 = 0.1;
/// Idler (front) and sprocket (rear) in the hull frame: (x from the first or last
/// station, z above the wheel centres at rest, radius), m.
const IDLER: (f64, f64, f64) = (0.55, 0.25, 0.24);
const SPROCKET: (f64, f64, f64) = (-0.5, 0.3, 0.26);
/// Points on each of the idler's and sprocket's arcs.
const ARC_POINTS: usize = 5;

/// The geometry the view needs, and the `/tf` and `/track` messages, built once and
/// updated in place for every frame (no allocation per frame).
#[derive(Debug, Clone)]
pub struct View {
    stations: [f64; STATIONS],
    road: Arc<Profile>,
    tf: FrameTransforms,
    belt: SceneUpdate,
}

/// A time stamp from a log time (ns).
fn stamp(time: u64) -> Timestamp {
    Timestamp::new((time / 1_000_000_000) as u32, (time % 1_000_000_000) as u32)
}

fn vec3(x: f64, y: f64, z: f64) -> Vector3 {
    Vector3 { x, y, z }
}

fn point(x: f64, z: f64) -> Point3 {
    Point3 { x, y: 0.0, z }
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

/// A rotation by `angle` (rad) about +y.
fn about_y(angle: f64) -> Quaternion {
    let h = 0.5 * angle;
    Quaternion {
        x: 0.0,
        y: h.sin(),
        z: 0.0,
        w: h.cos(),
    }
}

fn pose(position: Vector3, orientation: Quaternion) -> Option<Pose> {
    Some(Pose {
        position: Some(position),
        orientation: Some(orientation),
    })
}

fn identity() -> Option<Pose> {
    pose(vec3(0.0, 0.0, 0.0), about_y(0.0))
}

fn entity(time: u64, frame: &str, id: &str, locked: bool) -> SceneEntity {
    SceneEntity {
        timestamp: Some(stamp(time)),
        frame_id: frame.to_string(),
        id: id.to_string(),
        lifetime: Some(Duration::new(0, 0)),
        frame_locked: locked,
        ..Default::default()
    }
}

impl View {
    /// The view of a vehicle with wheel stations `stations` (m, ahead of the centre of
    /// mass positive) on `road`.
    pub fn new(stations: [f64; STATIONS], road: Arc<Profile>) -> Self {
        let frame = |child: String| FrameTransform {
            timestamp: Some(stamp(0)),
            parent_frame_id: "world".into(),
            child_frame_id: child,
            translation: Some(vec3(0.0, 0.0, 0.0)),
            rotation: Some(about_y(0.0)),
        };
        let mut transforms = vec![frame("hull".into())];
        transforms.extend((1..=STATIONS).map(|i| frame(format!("wheel_{i}"))));
        let mut belt = entity(0, "world", "track", false);
        belt.lines.push(LinePrimitive {
            r#type: line_primitive::Type::LineLoop as i32,
            pose: identity(),
            thickness: 0.05,
            scale_invariant: false,
            points: vec![point(0.0, 0.0); STATIONS + 2 * ARC_POINTS],
            color: color(0.15, 0.15, 0.15, 1.0),
            colors: vec![],
            indices: vec![],
        });
        View {
            stations,
            road,
            tf: FrameTransforms { transforms },
            belt: SceneUpdate {
                deletions: vec![],
                entities: vec![belt],
            },
        }
    }

    /// Hull and wheel frames in `world` (`foxglove.FrameTransforms`) at sample `s`.
    pub fn transforms(&mut self, s: &Sample, time: u64) -> &FrameTransforms {
        let x = s.travel[0];
        let spin = about_y(x / VIEW_WHEEL_RADIUS);
        for (k, f) in self.tf.transforms.iter_mut().enumerate() {
            let (t, q) = match k {
                0 => (
                    vec3(x, 0.0, VIEW_WHEEL_RADIUS + VIEW_HULL_HEIGHT + s.body[0]),
                    about_y(-s.pitch[0]),
                ),
                _ => (
                    vec3(
                        x + self.stations[k - 1],
                        0.0,
                        VIEW_WHEEL_RADIUS + s.wheel_z[k - 1],
                    ),
                    spin,
                ),
            };
            f.timestamp = Some(stamp(time));
            f.translation = Some(t);
            f.rotation = Some(q);
        }
        &self.tf
    }

    /// A point (a, c) of the hull frame (m) in `world`.
    fn hull_point(s: &Sample, a: f64, c: f64) -> (f64, f64) {
        let phi = -s.pitch[0];
        let (sn, cs) = phi.sin_cos();
        let z0 = VIEW_WHEEL_RADIUS + VIEW_HULL_HEIGHT + s.body[0];
        (s.travel[0] + a * cs + c * sn, z0 - a * sn + c * cs)
    }

    /// The track belt (`foxglove.SceneUpdate` with the entity `track`) at sample `s`: a
    /// closed line strip under the wheels, around the idler and the sprocket, and along
    /// the top.
    pub fn track(&mut self, s: &Sample, time: u64) -> &SceneUpdate {
        let x = s.travel[0];
        let front = (
            self.stations[0] + IDLER.0,
            -VIEW_HULL_HEIGHT + IDLER.1,
            IDLER.2,
        );
        let rear = (
            self.stations[STATIONS - 1] + SPROCKET.0,
            -VIEW_HULL_HEIGHT + SPROCKET.1,
            SPROCKET.2,
        );
        let belt = &mut self.belt.entities[0];
        belt.timestamp = Some(stamp(time));
        let points = &mut belt.lines[0].points;
        // an arc of the wheel at hull-frame centre (a, c) and radius rho, from angle a0
        // to a1 (rad, measured from +x towards +z)
        let arc = |points: &mut [Point3], (a, c, rho): (f64, f64, f64), a0: f64, a1: f64| {
            for (k, p) in points.iter_mut().enumerate() {
                let u = a0 + (a1 - a0) * k as f64 / (ARC_POINTS - 1) as f64;
                let (px, pz) = Self::hull_point(s, a + rho * u.cos(), c + rho * u.sin());
                *p = point(px, pz);
            }
        };
        // over the idler from the top, forward and down
        arc(&mut points[..ARC_POINTS], front, 0.5 * PI, -0.5 * PI);
        for (i, st) in self.stations.iter().enumerate() {
            points[ARC_POINTS + i] = point(x + st, s.wheel_z[i]);
        }
        // around the sprocket from the bottom, back and up
        arc(
            &mut points[ARC_POINTS + STATIONS..],
            rear,
            -0.5 * PI,
            -1.5 * PI,
        );
        &self.belt
    }

    /// Whether `/scene` is due at distance `x` (m) when it was last sent at `last`:
    /// first, and whenever the hull has come within [`ROAD_MARGIN`] of the strip's end.
    pub(crate) fn scene_due(last: Option<f64>, x: f64) -> bool {
        last.is_none_or(|x0| x >= x0 + ROAD_AHEAD - ROAD_MARGIN || x < x0 - ROAD_BEHIND)
    }

    /// The hull, the wheels and the road strip around distance `s.travel[0]`
    /// (`foxglove.SceneUpdate`).
    pub fn scene(&self, s: &Sample, time: u64) -> SceneUpdate {
        let x = s.travel[0];
        let (front, rear) = (self.stations[0], self.stations[STATIONS - 1]);
        let mut hull = entity(time, "hull", "hull", true);
        hull.cubes.push(CubePrimitive {
            pose: pose(vec3(0.5 * (front + rear), 0.0, 0.25), about_y(0.0)),
            size: Some(vec3(front - rear + 1.2, 1.4, 0.9)),
            color: color(0.35, 0.45, 0.3, 0.9),
        });
        let d = 2.0 * VIEW_WHEEL_RADIUS;
        let mut entities = vec![hull];
        for i in 0..STATIONS {
            let frame = format!("wheel_{}", i + 1);
            let mut wheel = entity(time, &frame, &frame, true);
            // a cylinder's axis is its z: turned onto the axle (+y)
            let axle = Quaternion {
                x: FRAC_1_SQRT_2,
                y: 0.0,
                z: 0.0,
                w: FRAC_1_SQRT_2,
            };
            wheel.cylinders.push(CylinderPrimitive {
                pose: pose(vec3(0.0, 0.0, 0.0), axle),
                size: Some(vec3(d, d, 0.25)),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color: color(0.1, 0.1, 0.1, 1.0),
            });
            // three spokes on the outer face, so that the spin shows
            let mut spokes = Vec::with_capacity(6);
            for k in 0..3 {
                let u = k as f64 * PI / 3.0;
                let (c, sn) = (
                    0.9 * VIEW_WHEEL_RADIUS * u.cos(),
                    0.9 * VIEW_WHEEL_RADIUS * u.sin(),
                );
                spokes.push(Point3 {
                    x: c,
                    y: 0.13,
                    z: sn,
                });
                spokes.push(Point3 {
                    x: -c,
                    y: 0.13,
                    z: -sn,
                });
            }
            wheel.lines.push(LinePrimitive {
                r#type: line_primitive::Type::LineList as i32,
                pose: identity(),
                thickness: 0.03,
                scale_invariant: false,
                points: spokes,
                color: color(0.8, 0.8, 0.75, 1.0),
                colors: vec![],
                indices: vec![],
            });
            entities.push(wheel);
        }
        let n = ((ROAD_BEHIND + ROAD_AHEAD) / ROAD_STEP).round() as usize;
        let points = (0..=n)
            .map(|k| {
                let xi = x - ROAD_BEHIND + k as f64 * ROAD_STEP;
                point(xi, self.road.eval(xi).0)
            })
            .collect();
        let mut road = entity(time, "world", "road", false);
        road.lines.push(LinePrimitive {
            r#type: line_primitive::Type::LineStrip as i32,
            pose: identity(),
            thickness: 0.04,
            scale_invariant: false,
            points,
            color: color(0.6, 0.4, 0.2, 1.0),
            colors: vec![],
            indices: vec![],
        });
        entities.push(road);
        SceneUpdate {
            deletions: vec![],
            entities,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view() -> View {
        let road = Profile::new(-20.0, 0.05, vec![0.0; 4000]).unwrap();
        View::new([1.35, 0.69, 0.02, -0.66, -1.32], Arc::new(road))
    }

    fn at(x: f64) -> Sample {
        Sample {
            travel: [x, 10.0, 0.0],
            ..Default::default()
        }
    }

    #[test]
    fn a_wheel_turns_through_x_over_r_as_it_rolls() {
        let mut v = view();
        // a quarter turn of the drawn wheel
        let x = 0.5 * PI * VIEW_WHEEL_RADIUS;
        let tf = v.transforms(&at(x), 0).clone();
        assert_eq!(tf.transforms.len(), STATIONS + 1);
        let q = tf.transforms[1].rotation.unwrap();
        assert!((q.y - (PI / 4.0).sin()).abs() < 1e-12 && (q.w - (PI / 4.0).cos()).abs() < 1e-12);
        // the hull is level at zero pitch, and a nose-up pitch is a negative turn about +y
        assert_eq!(tf.transforms[0].rotation.unwrap().y, 0.0);
        let mut s = at(x);
        s.pitch[0] = 0.02;
        assert!(v.transforms(&s, 0).transforms[0].rotation.unwrap().y < 0.0);
    }

    #[test]
    fn the_belt_runs_under_every_wheel_and_around_both_ends() {
        let mut v = view();
        let mut s = at(3.0);
        s.wheel_z = [0.01, -0.02, 0.0, 0.03, 0.0];
        let belt = v.track(&s, 0).entities[0].lines[0].clone();
        assert_eq!(belt.r#type, line_primitive::Type::LineLoop as i32);
        assert_eq!(belt.points.len(), STATIONS + 2 * ARC_POINTS);
        // the lower run touches each wheel's bottom
        for (i, st) in [1.35, 0.69, 0.02, -0.66, -1.32].iter().enumerate() {
            let p = belt.points[ARC_POINTS + i];
            assert!((p.x - (3.0 + st)).abs() < 1e-12 && (p.z - s.wheel_z[i]).abs() < 1e-12);
        }
        // the idler is ahead of the first wheel and the sprocket behind the last
        let xs: Vec<f64> = belt.points.iter().map(|p| p.x).collect();
        let (lo, hi) = xs
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        assert!(hi > 3.0 + 1.35 + 0.5 && lo < 3.0 - 1.32 - 0.5);
    }

    #[test]
    fn the_road_is_sent_first_then_only_when_its_end_comes_near() {
        assert!(View::scene_due(None, 0.0));
        assert!(!View::scene_due(Some(0.0), ROAD_AHEAD - ROAD_MARGIN - 0.01));
        assert!(View::scene_due(Some(0.0), ROAD_AHEAD - ROAD_MARGIN));
        let scene = view().scene(&at(5.0), 0);
        let road = &scene.entities.last().unwrap().lines[0];
        let first = road.points.first().unwrap().x;
        let last = road.points.last().unwrap().x;
        assert!(
            (first - (5.0 - ROAD_BEHIND)).abs() < 1e-9 && (last - (5.0 + ROAD_AHEAD)).abs() < 1e-9
        );
        assert_eq!(scene.entities.len(), 2 + STATIONS);
    }
}
