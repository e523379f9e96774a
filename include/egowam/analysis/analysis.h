#pragma once
// Looking inside a trained run, for the study's report:
//   - trunk embeddings of training samples of each embodiment, projected to 2-D by PCA and
//     coloured by embodiment (the paper's UMAP figure), with a k-NN embodiment-mixing measure;
//   - world-head samples next to their ground truth (the world head is dropped at inference,
//     so this is the only place its predictions are seen).
// Both read the run's newest checkpoint and its config (datasets, caches, encoder weights).
// Torch-free header: the study and the CLI include it.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace egowam::analysis {

struct EmbeddingSummary {
  int64_t points_per_embodiment = 0;
  int k = 0;
  /// Mean fraction of each point's k nearest neighbours (full embedding space, Euclidean)
  /// that belong to another embodiment.
  double other_fraction = 0;
  /// other_fraction divided by its value under random embodiment labels (same counts):
  /// 1 = embodiments fully mixed, 0 = fully separated.
  double mixing = 0;
  /// Variance fractions of the two principal components drawn.
  double explained[2] = {0, 0};
  std::string figure;
  /// The trunk sees an embodiment embedding and per-embodiment stems, so `mixing` is near 0
  /// by construction. Two probes that look past a constant embodiment offset:
  /// `centred_mixing` is `mixing` after subtracting each embodiment's mean embedding, and
  /// `phase_gap` is the mean |progress_i - progress_j| (progress = frame / last frame of the
  /// episode, in [0, 1]) between each point and its nearest neighbour of another embodiment
  /// (centred), divided by that gap averaged over all cross-embodiment pairs: 0 = the nearest
  /// other-embodiment sample is at the same point of the task, 1 = no better than chance.
  double centred_mixing = 0;
  double phase_gap = 0;
};

/// The measures of EmbeddingSummary (other_fraction, mixing, centred_mixing, phase_gap) for
/// `n` embeddings stored row-major in `x` ([n, dim]) with embodiment labels and progress in
/// [0, 1]; needs two labels and n > k.
EmbeddingSummary embodiment_alignment(const std::vector<double>& x, int64_t dim, const std::vector<int64_t>& labels,
                                      const std::vector<double>& progress, int k);

/// Embeds `points` training samples per embodiment (spread evenly over the run's training
/// frames, no augmentation) with the trunk of the newest checkpoint of `run_dir`: the
/// mean of its action-token outputs. Writes the 2-D PCA scatter to `png` and returns the
/// k-NN mixing. Throws egowam::Error when the run has fewer than two embodiments.
EmbeddingSummary embedding_projection(const std::string& run_dir, int64_t points, int k, const std::string& png,
                                      uint64_t seed = 0);

/// For a run with a world head: `samples` training samples per embodiment, each a row of
/// the head's sampled prediction next to its target, written to `png`:
///   flow3d: the ego frame at t with each query's 3D flow projected as an arrow, target
///           green, prediction red (intrinsics fitted to the queries' pixels and 3D points);
///   pixel:  frame at t+T | VAE decode of the target latent | decode of the prediction;
///   dino:   frame at t+T | target features as PCA-RGB | prediction in the same basis.
/// Returns the mean squared error of prediction against target over the samples drawn
/// (in the target's units); throws for a run whose head is `none`.
double world_samples(const std::string& run_dir, int samples, const std::string& png, uint64_t seed = 0);

/// How much of its target a world head predicts on frames it did not train on.
struct WorldFit {
  int64_t samples = 0, elements = 0;
  double mse = 0;        ///< of the mean of `draws` samples against the target
  double variance = 0;   ///< of the target about its mean over the samples (per element position)
  double explained = 0;  ///< 1 - mse / variance: 0 = no better than the mean target, 1 = exact
  /// The same head given another sample's trunk tokens (sample i predicts from the future tokens
  /// of the sample half the batch away, of another episode; its own queries and noise): a head
  /// that reads the observation does worse with them. gap: the mean over samples of each
  /// sample's (squared error shuffled - squared error) over its counted elements, divided by
  /// `variance`, with a 95 % t-interval over samples; a head that ignores its input has gap 0.
  double mse_shuffled = 0;
  double gap = 0, gap_lower = 0, gap_upper = 0;
  /// flow3d with tracks that record parts: the variance explained on the queries of each part
  /// ("static", "object", "agent"; 1 - mse / variance about that part's mean flow; NaN where the
  /// part does not move, as the static scene's stabilised flow), its mse (m^2) and how many known
  /// query points each had. Empty otherwise.
  std::map<std::string, double> part_explained, part_mse;
  std::map<std::string, int64_t> part_elements;
};

/// For each embodiment of `heldout` (embodiment -> dataset folders the run did not train on,
/// with the target caches its head needs): `samples` frames spread over the folders' train
/// split, the head's conditional mean estimated by averaging `draws` samples, and the
/// fraction of the target's variance it explains (flow3d: over known points only), and the
/// same with the trunk tokens shuffled across samples. A head that learned nothing scores <= 0
/// and has no gap; one predicting only static points scores ~0 on flow.
std::map<std::string, WorldFit> world_fit(const std::string& run_dir,
                                          const std::map<std::string, std::vector<std::string>>& heldout,
                                          int samples = 64, int draws = 4, uint64_t seed = 0);

}  // namespace egowam::analysis
