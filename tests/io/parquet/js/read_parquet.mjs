// Reads a Parquet file with hyparquet (an independent pure-JavaScript reader; snappy built in,
// gzip and zstd from hyparquet-compressors) and prints {"rows": N, "columns": {name: [values]}}
// as JSON: BigInts as numbers, byte arrays as arrays of numbers; and each column's encodings.
//   node read_parquet.mjs FILE.parquet
import * as fs from 'node:fs';
import { parquetMetadata, parquetReadObjects } from 'hyparquet';
import { compressors } from 'hyparquet-compressors';

const file = process.argv[2];
const bytes = fs.readFileSync(file);
const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
const metadata = parquetMetadata(buffer);
const rows = await parquetReadObjects({ file: buffer, compressors, utf8: false });
const plain = (v) => {
  if (typeof v === 'bigint') return Number(v);
  if (v instanceof Uint8Array) return Array.from(v);
  if (Array.isArray(v)) return v.map(plain);
  if (v && typeof v === 'object') return Object.fromEntries(Object.entries(v).map(([k, x]) => [k, plain(x)]));
  return v;
};
const columns = {};
for (const row of rows)
  for (const [name, value] of Object.entries(row)) (columns[name] ??= []).push(plain(value));
const kv = Object.fromEntries((metadata.key_value_metadata ?? []).map((e) => [e.key, e.value]));
// Each leaf column's encodings in the first row group, by its dotted path.
const encodings = Object.fromEntries(
  (metadata.row_groups[0]?.columns ?? []).map((c) => [c.meta_data.path_in_schema.join('.'), c.meta_data.encodings]));
console.log(JSON.stringify({ rows: Number(metadata.num_rows), row_groups: metadata.row_groups.length, metadata: kv, columns,
                             encodings }));
