#pragma once
// Analytic forward FLOPs (2 per multiply-add) from matmul shapes, for the model bench's
// throughput figures and each world head's flops(). Torch-free.
namespace egowam::model::flops {

/// rows x in -> rows x out.
inline double linear(double rows, double in, double out) { return 2 * rows * in * out; }
/// QK^T and AV of n queries over m keys of width d.
inline double attention(double n, double m, double d) { return 2 * 2 * n * m * d; }

/// One Block (model/block.h) over n tokens of width d; cross-attention to m tokens of width
/// dc; adaLN modulation from cond_rows rows of width cond_width.
inline double block(double n, double d, double mlp_ratio, double m = 0, double dc = 0, double cond_rows = 0,
                    double cond_width = 0) {
  double f = linear(n, d, 3 * d) + attention(n, n, d) + linear(n, d, d);
  if (m > 0) f += linear(n, d, d) + linear(m, dc, 2 * d) + attention(n, m, d) + linear(n, d, d);
  f += 2 * linear(n, d, mlp_ratio * d);
  if (cond_rows > 0) f += linear(cond_rows, cond_width, 6 * d);
  return f;
}

/// The sinusoidal time embedding followed by its MLP, into width d.
inline double time_embedding(double d) { return linear(1, 256, d) + linear(1, d, d); }

}  // namespace egowam::model::flops
