#include "egowam/data/relabel.h"

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/io/dataset.h"
#include "egowam/io/episode_store.h"

namespace egowam::data {

int64_t relabel_dataset(const std::string& src, const std::string& dst, const RelabelOptions& options) {
  check(!options.embodiment.empty(), "relabel: the embodiment name is empty");
  check_embodiment(options.embodiment, "relabel --embodiment");
  fs::check_output_apart(dst, src);  // not the source, inside it, or around it
  const io::Dataset dataset = io::Dataset::open(src);
  check(dataset.size() > 0, src, ": the dataset has no episodes to relabel");
  for (const auto& name : dataset.embodiments())
    check(name != options.embodiment, src, ": already holds episodes of embodiment '", options.embodiment,
          "'; relabelling needs a new name");
  io::DatasetWriterOptions writer_options;
  writer_options.source = dataset.manifests().front().source + "+relabel";
  writer_options.overwrite = options.overwrite;
  writer_options.compression = options.compression;
  io::DatasetWriter writer(dst, writer_options);
  Progress progress("relabel " + options.embodiment, dataset.size(), "episodes");
  for (const io::EpisodeEntry& entry : dataset.episodes()) {
    Episode episode = io::read_episode(entry.path);
    episode.meta.embodiment = options.embodiment;
    writer.add(episode, entry.split);
    progress.tick();
  }
  writer.finish();
  progress.finish();
  return dataset.size();
}

}  // namespace egowam::data
