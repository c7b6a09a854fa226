// Fuzz target for the importers that read one file (prep/import.h): the
// first byte picks the source (AMASS .npz, HumanAct12 pickle, Human3.6M
// .npz with its object array, UESTC's pickle beside fixed info/ files), the
// rest is
// the file. Whatever the file, a source either refuses it with
// core::InputError (a bad file) or reads every item into sound sequences or
// rejects; any other exception, a crash or an unsound sequence is a bug.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/error.h"
#include "core/sequence.h"
#include "prep/import.h"

namespace {

std::string ScratchFile(const char* suffix) {
  static const std::string base = "/tmp/dsag-fuzz-import-" + std::to_string(getpid());
  return base + suffix;
}

// Removes the scratch file (and the UESTC folder) however the input ends.
struct Scratch {
  std::string file, folder;
  ~Scratch() {
    std::error_code ec;
    std::filesystem::remove(file, ec);
    if (!folder.empty()) std::filesystem::remove_all(folder, ec);
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace dsag;
  if (size < 1) return 0;
  prep::ImportOptions options;
  static const char* const kSources[4] = {"amass", "humanact12", "h36m", "uestc"};
  options.source = kSources[data[0] % 4];
  options.in = ScratchFile(options.source == "humanact12" ? ".pkl" : ".npz");
  options.up = options.source == "amass" ? "z" : ((data[0] >> 2) % 2 ? "auto" : "y");
  Scratch scratch{options.in, ""};
  std::string& file = scratch.file;
  if (options.source == "uestc") {
    scratch.folder = ScratchFile("-uestc");
    // The folder: the pickle plus two videos' info files.
    options.in = ScratchFile("-uestc");
    std::filesystem::create_directories(options.in + "/info");
    file = options.in + "/vibe_cache_refined.pkl";
    std::ofstream(options.in + "/info/names.txt") << "a0_d1_p001_c1_color.avi\na3_d2_p005_c2_color.avi\n";
    std::ofstream(options.in + "/info/num_frames_min.txt") << "4\n9\n";
    std::ofstream(options.in + "/info/action_classes.txt") << "zero\none\ntwo\nthree\n";
  }
  if (std::FILE* f = std::fopen(file.c_str(), "wb")) {
    std::fwrite(data + 1, 1, size - 1, f);
    std::fclose(f);
  } else {
    std::abort();
  }
  std::unique_ptr<prep::ImportSource> source;
  try {
    source = options.source == "amass"        ? prep::MakeAmassSource(options)
             : options.source == "humanact12" ? prep::MakeHumanAct12Source(options)
             : options.source == "h36m"       ? prep::MakeH36mSource(options)
                                              : prep::MakeUestcSource(options);
  } catch (const core::InputError&) {
    return 0;
  }
  core::Dataset d;
  d.skeleton = source->skeleton();
  for (const prep::ActionClass& c : source->classes()) d.class_names.push_back(c.name);
  for (int64_t i = 0; i < source->num_items(); ++i) {
    prep::ImportedItem item;
    try {
      item = source->Read(i);
    } catch (const core::InputError&) {
      continue;  // RunImport makes it an `unreadable` reject
    }
    for (const core::Sequence& s : item.sequences)
      if (!core::CheckSequence(d.skeleton, d.class_names.size(), s).empty()) std::abort();
    if (item.sequences.empty() && item.rejects.empty()) std::abort();
  }
  return 0;
}
