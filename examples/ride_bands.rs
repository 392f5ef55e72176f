//! Where the comfort metric's mean square lies: the W_k-weighted heave acceleration mean
//! square of the nominal flexible vehicle per frequency band, for the passive car and each
//! controller of a design folder, on an ISO 8608 road
//! ([`suspmu::ride::spectral::spectral_metrics_between`]):
//! `cargo run --release --example ride_bands -- CONFIG DIR [SPEED] [CLASS]`
//! (default 20 m/s, class C; the full-order controllers of the folder).
use std::path::Path;
use suspmu::app::simulate::{load_controllers, ControllerChoice};
use suspmu::ride::spectral::spectral_metrics_between;
use suspmu::ride::{ride_model, RoadClass, RoadSpec, SpectralSettings};

/// Band edges [Hz]: body modes, the W_k plateau in three parts, the tyre hop, above.
const EDGES: [f64; 8] = [0.05, 2.0, 4.0, 6.5, 8.5, 10.0, 13.0, 100.0];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [config, dir, rest @ ..] = args.as_slice() else {
        return Err("usage: ride_bands CONFIG DIR [SPEED] [CLASS]".into());
    };
    let speed: f64 = rest.first().map_or(Ok(20.0), |v| v.parse())?;
    let class = RoadClass::parse(rest.get(1).map_or("C", String::as_str))?;
    let (_, spec) = suspmu::config::load(Some(Path::new(config)), &[])?;
    let car = spec.vehicle;
    let model = ride_model(
        &car,
        &suspmu::vehicle::flexible(&car, &spec.flexible)?,
        &spec.actuator,
    )?;
    let road = RoadSpec::from_class(class, speed)?;
    let controllers = load_controllers(Path::new(dir), ControllerChoice::Full)?;
    let mut loops = vec![("passive".to_string(), None)];
    loops.extend(controllers.iter().map(|(n, k)| (n.clone(), Some(k))));
    print!("{:16}", "band [Hz]");
    for b in EDGES.windows(2) {
        print!("{:>11}", format!("{}-{}", b[0], b[1]));
    }
    println!("{:>11}{:>9}", "total", "rms");
    let settings = SpectralSettings::default();
    for (name, k) in loops {
        print!("{name:16}");
        let mut total = 0.0f64;
        for b in EDGES.windows(2) {
            let r = spectral_metrics_between(&model, k, &road, (b[0], b[1]), &settings)?;
            let ms = r.metrics.heave_acc_wk_rms.powi(2);
            total += ms;
            print!("{ms:11.4}");
        }
        println!("{total:11.4}{:9.4}", total.sqrt());
    }
    Ok(())
}
