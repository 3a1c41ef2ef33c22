#![no_main]
//! The model-file reader on arbitrary text: refuse or accept, never panic; an accepted model
//! round-trips through its own JSON.
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(file) = files::model_file::ModelFile::from_json(text, Path::new("fuzz.json")) {
        let back = files::model_file::ModelFile::from_json(&file.to_json(), Path::new("fuzz.json")).expect("round trip");
        assert_eq!(back.model.n(), file.model.n());
        let _ = file.model.markov(3);
    }
});
