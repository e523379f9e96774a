// Writes Parquet fixtures for egowam's reader with an independent implementation: arrow-rs's
// Parquet writer (parquet-wasm), from tables built with Apache Arrow JS. Each file comes with
// <name>.json: every value as written, which tests/io/parquet/parquet_test.cpp compares.
//   node make_fixtures.mjs OUT_DIR
import * as fs from 'node:fs';
import * as path from 'node:path';
import { fileURLToPath } from 'node:url';
import { Table, vectorFromArray, FixedSizeList, List, Field, Float32, Float64, Int32, Int64, Utf8, Binary, Bool,
         Struct, tableToIPC } from 'apache-arrow';

import * as pw from 'parquet-wasm/esm';

// The package's node build does not load (CommonJS in an ES module package): the ES module
// build, initialised with its WebAssembly bytes.
const wasm = fileURLToPath(new URL('./node_modules/parquet-wasm/esm/parquet_wasm_bg.wasm', import.meta.url));
pw.initSync({ module: fs.readFileSync(wasm) });

const out = process.argv[2];
if (!out) {
  console.error('usage: node make_fixtures.mjs OUT_DIR');
  process.exit(2);
}
fs.mkdirSync(out, { recursive: true });

const rows = 100;
const f32 = Math.fround;
// Values as LeRobot stores them: per-frame scalars, fixed-size float vectors, tasks, images.
const columns = {
  timestamp: Array.from({ length: rows }, (_, i) => f32(i / 30)),
  frame_index: Array.from({ length: rows }, (_, i) => i % 40),
  episode_index: Array.from({ length: rows }, (_, i) => Math.floor(i / 40)),
  index: Array.from({ length: rows }, (_, i) => 1000 + i),
  'observation.state': Array.from({ length: rows }, (_, i) => Array.from({ length: 14 }, (_, k) => f32(Math.sin(i * 0.1 + k)))),
  action: Array.from({ length: rows }, (_, i) => Array.from({ length: 6 }, (_, k) => f32((i % 7) * 0.25 - k))),
  // Few distinct values: dictionary pages when the writer uses them.
  task: Array.from({ length: rows }, (_, i) => ['pick the cup', 'place it on the saucer', 'done'][i % 3]),
  'next.done': Array.from({ length: rows }, (_, i) => i % 40 === 39),
  reward: Array.from({ length: rows }, (_, i) => i * 0.5 - 7.25),
  // Nulls in a flat column and in a list column (null rows and empty lists).
  maybe: Array.from({ length: rows }, (_, i) => (i % 5 === 2 ? null : i * 3 - 50)),
  ragged: Array.from({ length: rows }, (_, i) => (i % 9 === 4 ? null : Array.from({ length: i % 4 }, (_, k) => f32(i + k / 8)))),
  'observation.image': Array.from({ length: rows }, (_, i) => ({
    bytes: Uint8Array.from({ length: 3 + (i % 11) }, (_, k) => (i * 7 + k * 13) % 256),
    path: i % 6 === 0 ? null : `frame_${String(i).padStart(6, '0')}.png`,
  })),
};

const f32Field = new Field('element', new Float32(), false);
const table = new Table({
  timestamp: vectorFromArray(columns.timestamp, new Float32()),
  frame_index: vectorFromArray(columns.frame_index.map(BigInt), new Int64()),
  episode_index: vectorFromArray(columns.episode_index.map(BigInt), new Int64()),
  index: vectorFromArray(columns.index.map(BigInt), new Int64()),
  'observation.state': vectorFromArray(columns['observation.state'], new FixedSizeList(14, f32Field)),
  action: vectorFromArray(columns.action, new FixedSizeList(6, f32Field)),
  task: vectorFromArray(columns.task, new Utf8()),
  'next.done': vectorFromArray(columns['next.done'], new Bool()),
  reward: vectorFromArray(columns.reward, new Float64()),
  maybe: vectorFromArray(columns.maybe, new Int32()),
  ragged: vectorFromArray(columns.ragged, new List(new Field('element', new Float32(), true))),
  'observation.image': vectorFromArray(columns['observation.image'],
    new Struct([new Field('bytes', new Binary(), true), new Field('path', new Utf8(), true)])),
});
const ipc = tableToIPC(table, 'stream');

const variants = [
  // LeRobot's own files come from pyarrow: v1 pages, dictionaries, snappy.
  { name: 'v1_snappy_dictionary', version: pw.WriterVersion.V1, codec: pw.Compression.SNAPPY, dictionary: true, group: 37 },
  { name: 'v2_zstd_plain', version: pw.WriterVersion.V2, codec: pw.Compression.ZSTD, dictionary: false, group: 64 },
  { name: 'v1_gzip_plain', version: pw.WriterVersion.V1, codec: pw.Compression.GZIP, dictionary: false, group: 100 },
  { name: 'v2_uncompressed_dictionary', version: pw.WriterVersion.V2, codec: pw.Compression.UNCOMPRESSED, dictionary: true, group: 25 },
  // The remaining value encodings, chosen per column.
  { name: 'v2_snappy_encodings', version: pw.WriterVersion.V2, codec: pw.Compression.SNAPPY, dictionary: false, group: 50,
    encodings: { reward: pw.Encoding.BYTE_STREAM_SPLIT, timestamp: pw.Encoding.BYTE_STREAM_SPLIT,
                 task: pw.Encoding.DELTA_LENGTH_BYTE_ARRAY } },
];
for (const v of variants) {
  let props = new pw.WriterPropertiesBuilder()
    .setWriterVersion(v.version)
    .setCompression(v.codec)
    .setDictionaryEnabled(v.dictionary)
    .setMaxRowGroupSize(v.group)
    .setDataPageSizeLimit(512);  // several pages per chunk
  for (const [column, encoding] of Object.entries(v.encodings ?? {})) props = props.setColumnEncoding(column, encoding);  // the builder is consumed
  const built = props.build();
  const bytes = pw.writeParquet(pw.Table.fromIPCStream(ipc), built);
  fs.writeFileSync(path.join(out, `${v.name}.parquet`), bytes);
}
const json = { rows, columns: { ...columns } };
json.columns['observation.image'] = columns['observation.image'].map((x) => ({ bytes: Array.from(x.bytes), path: x.path }));
fs.writeFileSync(path.join(out, 'expected.json'), JSON.stringify(json));

// EgoVerse's processed_v2 `prestacked_float32` features: a (chunk, dim) array per frame, stored
// as Hugging Face's Array2D, i.e. an Arrow list of lists with nullable fields (pyarrow's
// default), not fixed-size lists. Each frame holds the next `chunk` frames' values, the last
// one repeated past the end (EgoVerse's prestack_future). A second, ragged column and one with a
// null inner list are for the reader's errors.
const nestedRows = 60, chunk = 5, dim = 3;
const base = Array.from({ length: nestedRows }, (_, t) => Array.from({ length: dim }, (_, k) => f32(t * 0.5 + k - 1.25)));
const nested = {
  prestacked: base.map((_, t) => Array.from({ length: chunk }, (_, o) => base[Math.min(t + o, nestedRows - 1)])),
  ragged2: Array.from({ length: nestedRows }, (_, t) => Array.from({ length: 2 }, (_, o) => Array.from({ length: t === 17 && o === 1 ? 2 : 3 }, (_, k) => f32(t + o + k)))),
  holed: Array.from({ length: nestedRows }, (_, t) => Array.from({ length: 2 }, (_, o) => (t === 23 && o === 0 ? null : [f32(t), f32(o)]))),
};
const inner = () => new List(new Field('item', new Float32(), true));
const nestedTable = new Table({
  prestacked: vectorFromArray(nested.prestacked, new List(new Field('item', inner(), true))),
  ragged2: vectorFromArray(nested.ragged2, new List(new Field('item', inner(), true))),
  holed: vectorFromArray(nested.holed, new List(new Field('item', inner(), true))),
});
const nestedProps = new pw.WriterPropertiesBuilder()
  .setWriterVersion(pw.WriterVersion.V1)
  .setCompression(pw.Compression.SNAPPY)
  .setDictionaryEnabled(true)
  .setMaxRowGroupSize(25)
  .setDataPageSizeLimit(256)
  .build();
fs.writeFileSync(path.join(out, 'v1_snappy_nested.parquet'),
                 pw.writeParquet(pw.Table.fromIPCStream(tableToIPC(nestedTable, 'stream')), nestedProps));
fs.writeFileSync(path.join(out, 'nested.json'), JSON.stringify({ rows: nestedRows, chunk, dim, prestacked: nested.prestacked }));
console.log(`wrote ${variants.length + 1} Parquet files, expected.json and nested.json to ${out}`);
