use super::*;
use crate::sim::scenario::Lighting;
use crate::sim::texture::{Photos, TextureLibrary};

fn setup(name: &str) -> (Scenario, City, TextureLibrary) {
    let sc = Scenario::builtin(name).expect("shipped").expect("valid");
    let city = City::new(&sc);
    let lib = TextureLibrary::build(&Photos::procedural(1), 4, 3, 2);
    (sc, city, lib)
}

fn sun(sc: &Scenario, l: &Lighting) -> Sun {
    Sun::new(l, sc.origin.lat_deg, sc.scenario.utc_start)
}

#[test]
fn scene_holds_every_kind_of_element_with_valid_geometry() {
    let (sc, city, lib) = setup("city-loop");
    let scene = city.scene(&lib, &sun(&sc, &sc.lighting[0]));
    assert!(
        scene.boxes.len() > city.buildings.list.len() + 100,
        "{} boxes",
        scene.boxes.len()
    );
    assert!(scene.ground.len() > 500, "{} patches", scene.ground.len());
    for b in &scene.boxes {
        assert!((0..3).all(|a| b.min[a] < b.max[a]), "{b:?}");
        assert!(b
            .faces
            .iter()
            .all(|f| (f.texture as usize) < scene.textures.len()));
        assert!(b.illumination.iter().all(|e| e.is_finite() && *e >= 0.0));
    }
    for g in &scene.ground {
        assert!(g.min[0] < g.max[0] && g.min[1] < g.max[1], "{g:?}");
    }
    let tall = scene.boxes.iter().filter(|b| b.max[2] >= 20.0).count();
    assert!(tall > 10, "canyon buildings: {tall}");
    let trunks = scene
        .boxes
        .iter()
        .filter(|b| b.faces[0].texture == lib.bark)
        .count();
    let posts = scene
        .boxes
        .iter()
        .filter(|b| b.faces[0].texture == lib.post)
        .count();
    let cars = scene
        .boxes
        .iter()
        .filter(|b| {
            lib.car_ends.contains(&b.faces[0].texture) || lib.car_ends.contains(&b.faces[2].texture)
        })
        .count();
    assert!(
        trunks > 20 && posts > 20 && cars > 10,
        "trees {trunks}, posts {posts}, cars {cars}"
    );
    let markings = scene.ground.iter().filter(|g| g.layer == 3).count();
    assert!(markings > 200, "{markings}");
}

#[test]
fn tunnel_is_walled_covered_lamp_lit_and_dim_inside() {
    let (sc, city, lib) = setup("city-loop");
    let s = sun(&sc, &sc.lighting[0]);
    let scene = city.scene(&lib, &s);
    let t = &city.tunnels[0];
    assert_eq!(
        t.zone.nodes,
        vec![[2, 0]],
        "the intersection inside the tunnel"
    );
    let h = t.params.height_m;
    let ceilings: Vec<_> = scene
        .boxes
        .iter()
        .filter(|b| b.faces[4].texture == lib.tunnel_ceiling)
        .collect();
    assert_eq!(ceilings.len(), t.zone.segments.len() + t.zone.nodes.len());
    assert!(ceilings
        .iter()
        .all(|b| (b.min[2] - h).abs() < 1e-9 && b.illumination[4] == t.params.light as f32));
    let lamps: Vec<_> = scene
        .boxes
        .iter()
        .filter(|b| b.faces[0].texture == lib.tunnel_lamp && b.faces[0].emissive > 1.0)
        .collect();
    let length: f64 = t
        .zone
        .segments
        .iter()
        .map(|seg| {
            let r = city.grid.segment_rect(*seg);
            (r.max[0] - r.min[0]).max(r.max[1] - r.min[1])
        })
        .sum();
    assert!(
        (250.0..350.0).contains(&(length + 16.0)),
        "tunnel length {length}"
    );
    assert!(
        lamps.len() as f64 >= length / t.params.lamp_spacing_m - 2.0,
        "{} lamps",
        lamps.len()
    );
    // Inside: the road is lit by the lamps only; outside by the sun and sky.
    let centre = city.grid.node_xy([2, 0]);
    let road_inside = scene
        .ground
        .iter()
        .find(|g| {
            g.layer == 2
                && g.min[0] <= centre[0]
                && g.max[0] >= centre[0]
                && g.min[1] <= centre[1]
                && g.max[1] >= centre[1]
        })
        .expect("road");
    assert_eq!(road_inside.illumination, t.params.light as f32);
    assert!(scene.default_ground_illumination > 4.0 * road_inside.illumination);
    // Walls close the intersection's uncovered arms (east; south is the edge of the grid).
    let r = city.grid.node_rect([2, 0]);
    let walls = scene
        .boxes
        .iter()
        .filter(|b| b.faces[0].texture == lib.tunnel_wall && b.max[2] == h);
    let east_wall = walls
        .clone()
        .any(|b| (b.min[0] - r.max[0]).abs() < 1e-9 && b.min[1] <= r.min[1] + 1e-9);
    let south_wall = walls
        .clone()
        .any(|b| (b.max[1] - r.min[1]).abs() < 1e-9 && b.min[0] <= r.min[0] + 1e-9);
    let west_wall = walls.clone().any(|b| {
        (b.max[0] - r.min[0]).abs() < 1e-9
            && b.min[1] <= r.min[1] + 1e-9
            && b.max[1] >= r.max[1] - 1e-9
    });
    assert!(
        east_wall && south_wall && !west_wall,
        "east {east_wall} south {south_wall} west {west_wall}"
    );
}

#[test]
fn lighting_changes_illumination_but_not_geometry() {
    let (sc, city, lib) = setup("bus-line");
    let a = city.scene(&lib, &sun(&sc, &sc.lighting[0]));
    let b = city.scene(&lib, &sun(&sc, &sc.lighting[1]));
    assert_eq!(a.boxes.len(), b.boxes.len());
    assert_eq!(a.ground.len(), b.ground.len());
    assert!(a
        .boxes
        .iter()
        .zip(&b.boxes)
        .all(|(x, y)| x.min == y.min && x.max == y.max && x.faces == y.faces));
    let up = |s: &Scene| s.default_ground_illumination;
    assert!(up(&b) > up(&a), "noon {} vs morning {}", up(&b), up(&a));
    let facing = |s: &Scene, f: usize| {
        s.boxes
            .iter()
            .take(50)
            .map(|x| x.illumination[f])
            .sum::<f32>()
    };
    // Morning sun in the east lights east faces more than at noon relative to west faces.
    assert!(facing(&a, 1) / facing(&a, 0) > facing(&b, 1) / facing(&b, 0));
}

#[test]
fn open_road_has_few_close_landmarks() {
    let (_, open, _) = setup("open-road");
    let (_, canyon, _) = setup("canyon");
    let per_km = |c: &City| {
        let street_m: f64 = c
            .grid
            .segments()
            .iter()
            .map(|s| {
                let r = c.grid.segment_rect(*s);
                (r.max[0] - r.min[0]).max(r.max[1] - r.min[1])
            })
            .sum();
        c.buildings.list.len() as f64 / (street_m / 1000.0)
    };
    assert!(
        per_km(&open) * 3.0 < per_km(&canyon),
        "open {} vs canyon {}",
        per_km(&open),
        per_km(&canyon)
    );
}
