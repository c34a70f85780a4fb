//! Print what the packer puts into the FMUs, generated from the value-reference table:
//! `fdem-fmu-describe fmi2|fmi3|html`.

use std::process::ExitCode;

fn main() -> ExitCode {
    let what = std::env::args().nth(1).unwrap_or_default();
    let text = match what.as_str() {
        "fmi2" => fdem_fmu::describe::fmi2_xml(),
        "fmi3" => fdem_fmu::describe::fmi3_xml(),
        "html" => fdem_fmu::describe::index_html(),
        _ => {
            eprintln!("usage: fdem-fmu-describe fmi2|fmi3|html");
            return ExitCode::from(2);
        }
    };
    print!("{text}");
    ExitCode::SUCCESS
}
