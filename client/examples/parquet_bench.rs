//! Benchmark (not a test): what writing the runs table of a sweep costs under several
//! Parquet writer settings, and what one small file costs (the last flush of a short
//! sweep writes a few). The dim-2 runs rows of the sweep, in batches of `CHUNK` rows (env,
//! default 512, as hand-ins bring them), are written to a file in the temporary folder
//! (no fsync); it prints µs and bytes per row for each setting, the service's own
//! (`current`) among them.
//!
//! `cargo run -p tactbench --example parquet_bench -- [FILE]` (default `examples/tiny.toml`).

use arrow_schema::DataType;
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, Encoding, ZstdLevel};
use parquet::file::properties::{EnabledStatistics, WriterProperties, WriterPropertiesBuilder};
use parquet::schema::types::ColumnPath;
use std::path::Path;
use std::time::Instant;
use tactbench_schemas::sweep::Sweep;
use tactbench_tables::{run_batch, run_schema};
use tactbench_worker::job::{execute, sweep_planners};
use tactbench_worker::planners::check_spec;

fn batches(sweep: &Sweep, dim: u32) -> Vec<arrow_array::RecordBatch> {
    let planners = sweep_planners(sweep);
    let started = Instant::now();
    let outputs: Vec<_> = (0..sweep.jobs())
        .map(|i| execute(sweep, i, &planners, "bench0", "host"))
        .collect();
    println!(
        "running the {} jobs on one thread: {:.3} s",
        sweep.jobs(),
        started.elapsed().as_secs_f64()
    );
    let rows: Vec<_> = outputs
        .iter()
        .flat_map(|o| o.runs.iter())
        .filter(|r| r.dim == dim)
        .collect();
    rows.chunks(std::env::var("CHUNK").map_or(512, |c| c.parse().unwrap()))
        .map(|c| run_batch(c).unwrap())
        .collect()
}

/// The runs table's integer and string columns, by the schema's types.
fn columns_of(wanted: impl Fn(&DataType) -> bool) -> Vec<String> {
    run_schema()
        .fields()
        .iter()
        .filter(|f| wanted(f.data_type()))
        .map(|f| f.name().clone())
        .collect()
}

/// String columns with few values per file (all but the ids).
fn low_cardinality() -> Vec<String> {
    columns_of(|t| *t == DataType::Utf8)
        .into_iter()
        .filter(|c| c != "job_id" && c != "fingerprint")
        .collect()
}

fn base() -> WriterPropertiesBuilder {
    WriterProperties::builder().set_statistics_enabled(EnabledStatistics::Chunk)
}

fn settings() -> Vec<(&'static str, WriterProperties)> {
    let zstd = Compression::ZSTD(ZstdLevel::try_new(1).unwrap());
    let ints = columns_of(|t| t.is_integer());
    let strs = columns_of(|t| *t == DataType::Utf8);
    let low = low_cardinality();
    let delta = |mut b: WriterPropertiesBuilder| {
        for c in ["point", "trial"] {
            b = b.set_column_encoding(ColumnPath::from(c), Encoding::DELTA_BINARY_PACKED);
        }
        b
    };
    let lowdict = |mut b: WriterPropertiesBuilder| {
        b = b.set_dictionary_enabled(false);
        for c in &low {
            b = b.set_column_dictionary_enabled(ColumnPath::from(c.as_str()), true);
        }
        b
    };
    let split = |mut b: WriterPropertiesBuilder, int_codec: Compression, str_codec: Compression| {
        b = b.set_dictionary_enabled(false);
        for c in &ints {
            b = b
                .set_column_encoding(ColumnPath::from(c.as_str()), Encoding::DELTA_BINARY_PACKED)
                .set_column_compression(ColumnPath::from(c.as_str()), int_codec);
        }
        for c in &strs {
            b = b.set_column_compression(ColumnPath::from(c.as_str()), str_codec);
        }
        b
    };
    let split_dict = |mut b: WriterPropertiesBuilder, int_codec: Compression| {
        b = b.set_dictionary_enabled(false);
        for c in &ints {
            b = b
                .set_column_encoding(ColumnPath::from(c.as_str()), Encoding::DELTA_BINARY_PACKED)
                .set_column_compression(ColumnPath::from(c.as_str()), int_codec);
        }
        for c in ["job_id", "fingerprint"] {
            b = b.set_column_compression(ColumnPath::from(c), zstd);
        }
        for c in &low {
            b = b
                .set_column_dictionary_enabled(ColumnPath::from(c.as_str()), true)
                .set_column_compression(ColumnPath::from(c.as_str()), Compression::UNCOMPRESSED);
        }
        b
    };
    vec![
        (
            "delta ints none, strs zstd",
            split(base(), Compression::UNCOMPRESSED, zstd).build(),
        ),
        (
            "delta ints snappy, strs zstd",
            split(base(), Compression::SNAPPY, zstd).build(),
        ),
        (
            "delta ints zstd, strs zstd",
            split(base(), zstd, zstd).build(),
        ),
        (
            "delta ints none, dict low none, ids zstd",
            split_dict(base(), Compression::UNCOMPRESSED).build(),
        ),
        (
            "same, no stats",
            split_dict(base(), Compression::UNCOMPRESSED)
                .set_statistics_enabled(EnabledStatistics::None)
                .build(),
        ),
        ("current, no stats on job_id, fingerprint", {
            let mut b = delta(base().set_compression(zstd).set_dictionary_enabled(false));
            for c in ["job_id", "fingerprint"] {
                b = b.set_column_statistics_enabled(ColumnPath::from(c), EnabledStatistics::None);
            }
            b.build()
        }),
        ("current, no stats on strings", {
            let mut b = delta(base().set_compression(zstd).set_dictionary_enabled(false));
            for c in &strs {
                b = b.set_column_statistics_enabled(
                    ColumnPath::from(c.as_str()),
                    EnabledStatistics::None,
                );
            }
            b.build()
        }),
        (
            "current: zstd1, no dict",
            delta(base().set_compression(zstd).set_dictionary_enabled(false)).build(),
        ),
        (
            "snappy, no dict",
            delta(
                base()
                    .set_compression(Compression::SNAPPY)
                    .set_dictionary_enabled(false),
            )
            .build(),
        ),
        (
            "none, no dict",
            delta(
                base()
                    .set_compression(Compression::UNCOMPRESSED)
                    .set_dictionary_enabled(false),
            )
            .build(),
        ),
        (
            "zstd1, dict all",
            delta(base().set_compression(zstd)).build(),
        ),
        (
            "zstd1, dict low",
            delta(lowdict(base().set_compression(zstd))).build(),
        ),
        (
            "none, dict all",
            delta(base().set_compression(Compression::UNCOMPRESSED)).build(),
        ),
        (
            "zstd1, no dict, no stats",
            delta(
                base()
                    .set_compression(zstd)
                    .set_dictionary_enabled(false)
                    .set_statistics_enabled(EnabledStatistics::None),
            )
            .build(),
        ),
        (
            "zstd1, dict low, no stats",
            delta(lowdict(base().set_compression(zstd)))
                .set_statistics_enabled(EnabledStatistics::None)
                .build(),
        ),
    ]
}

fn main() {
    let file = std::env::args()
        .nth(1)
        .unwrap_or_else(|| concat!(env!("CARGO_MANIFEST_DIR"), "/../examples/tiny.toml").into());
    let sweep = Sweep::parse(&std::fs::read_to_string(&file).unwrap(), &check_spec).unwrap();
    let dim = 2;
    let batches = batches(&sweep, dim);
    let rows: usize = batches.iter().map(|b| b.num_rows()).sum();
    small_files(&batches);
    let out = std::env::temp_dir().join("tactbench-parquet-bench.parquet");
    for round in 0..3 {
        for (name, props) in settings() {
            let started = Instant::now();
            let file = std::fs::File::create(&out).unwrap();
            let mut writer = ArrowWriter::try_new(file, batches[0].schema(), Some(props)).unwrap();
            for b in &batches {
                writer.write(b).unwrap();
            }
            writer.close().unwrap();
            let t = started.elapsed().as_secs_f64();
            let bytes = std::fs::metadata(Path::new(&out)).unwrap().len();
            if round == 2 {
                println!(
                    "{name:30} {:6.3} µs/row {:6.2} B/row ({rows} rows)",
                    t * 1e6 / rows as f64,
                    bytes as f64 / rows as f64
                );
            }
        }
    }
    let _ = std::fs::remove_file(&out);
}

/// Runs `write(i)` for 20 files `i` twice and prints the milliseconds per file of the
/// second time.
fn ms_each(what: &str, mut write: impl FnMut(usize)) {
    (0..20).for_each(&mut write);
    let started = Instant::now();
    (0..20).for_each(&mut write);
    println!(
        "{what}: {:.2} ms each",
        started.elapsed().as_secs_f64() * 1e3 / 20.0
    );
}

/// `batch` as a Snappy Parquet file in memory.
fn snappy_file(batch: &arrow_array::RecordBatch) -> Vec<u8> {
    let props = WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .set_dictionary_enabled(false)
        .build();
    let mut writer = ArrowWriter::try_new(Vec::new(), batch.schema(), Some(props)).unwrap();
    writer.write(batch).unwrap();
    writer.into_inner().unwrap()
}

/// The cost of one small file, as the last flush of a short sweep writes them.
fn small_files(batches: &[arrow_array::RecordBatch]) {
    let out = std::env::temp_dir().join("tactbench-parquet-small");
    std::fs::create_dir_all(&out).unwrap();
    let batch = batches[0].slice(0, 400.min(batches[0].num_rows()));
    let file = |i: usize, name: &str| out.join(format!("dim={i}/{name}"));
    ms_each("small file (400 rows, write_file incl. fsyncs)", |i| {
        let path = file(i, "part-1.parquet");
        tactbench_service::sink::write_file(&path, std::slice::from_ref(&batch), "s").unwrap()
    });
    ms_each("small file (400 rows, in memory)", |_| {
        snappy_file(&batch);
    });
    ms_each("small file (400 rows, in memory, then write_atomic)", |i| {
        let bytes = snappy_file(&batch);
        tactbench_tables::layout::write_atomic(&file(i, "part-2.parquet"), &bytes).unwrap()
    });
    ms_each("one fsync of a 1-byte file", |i| {
        std::fs::write(file(i, "empty"), b"x").unwrap();
        std::fs::File::open(file(i, "empty"))
            .unwrap()
            .sync_all()
            .unwrap()
    });
    let _ = std::fs::remove_dir_all(&out);
}
