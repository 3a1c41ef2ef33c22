#![no_main]
//! The data-CSV reader on arbitrary bytes: it may refuse them, never panic, and what it
//! accepts is finite and consistent.
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(rec) = files::record::Record::from_reader(data, Path::new("fuzz.csv"), None) {
        let n = rec.len();
        assert!(rec.columns.iter().all(|c| c.len() == n && c.iter().all(|v| v.is_finite())));
        let _ = rec.timing(None);
        let _ = rec.timing(Some(0.001));
        if let Some(name) = rec.names.first() {
            assert!(rec.channel(name).is_ok());
        }
    }
});
