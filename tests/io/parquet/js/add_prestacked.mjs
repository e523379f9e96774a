// Adds an EgoVerse processed_v2 `prestacked_float32` column to a LeRobot data file, written by
// arrow-rs (parquet-wasm) as Hugging Face's Array2D stores it: a nullable list of nullable lists
// of float32. Row t holds the values of rows t, t+1, ... t+chunk-1 of SOURCE (a vector column)
// within its episode, the episode's last row repeated past its end, as EgoVerse's
// prestack_future does; with --past it stacks rows t, t-1, ... instead (for the importer's check).
//   node add_prestacked.mjs IN.parquet OUT.parquet SOURCE NEW CHUNK [--past]
import * as fs from 'node:fs';
import { fileURLToPath } from 'node:url';
import { tableFromIPC, tableToIPC, Table, vectorFromArray, List, Field, Float32 } from 'apache-arrow';
import * as pw from 'parquet-wasm/esm';

const wasm = fileURLToPath(new URL('./node_modules/parquet-wasm/esm/parquet_wasm_bg.wasm', import.meta.url));
pw.initSync({ module: fs.readFileSync(wasm) });

const [input, output, source, name, chunkText, mode] = process.argv.slice(2);
const chunk = Number(chunkText);
if (!input || !output || !source || !name || !(chunk >= 1)) {
  console.error('usage: node add_prestacked.mjs IN.parquet OUT.parquet SOURCE NEW CHUNK [--past]');
  process.exit(2);
}
const table = tableFromIPC(pw.readParquet(fs.readFileSync(input)).intoIPCStream());
const values = Array.from(table.getChild(source).toArray(), (v) => Array.from(v));
const episodes = Array.from(table.getChild('episode_index').toArray(), Number);
const rows = values.length;
const stacked = values.map((_, t) => Array.from({ length: chunk }, (_, o) => {
  let r = t;
  for (let step = 0; step < o; ++step) {
    const next = mode === '--past' ? r - 1 : r + 1;
    if (next < 0 || next >= rows || episodes[next] !== episodes[t]) break;
    r = next;
  }
  return values[r];
}));
const columns = {};
for (const field of table.schema.fields) columns[field.name] = table.getChild(field.name);
columns[name] = vectorFromArray(stacked, new List(new Field('item', new List(new Field('item', new Float32(), true)), true)));
const props = new pw.WriterPropertiesBuilder().setCompression(pw.Compression.SNAPPY).build();
fs.writeFileSync(output, pw.writeParquet(pw.Table.fromIPCStream(tableToIPC(new Table(columns), 'stream')), props));
