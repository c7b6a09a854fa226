// Fuzz target for the importers that read one file (prep/import.h): the
// first byte picks the source (AMASS .npz, HumanAct12 pickle, Human3.6M
// .npz with its object array), the rest is
// the file. Whatever the file, a source either refuses it with
// core::InputError (a bad file) or reads every item into sound sequences or
// rejects; any other exception, a crash or an unsound sequence is a bug.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "core/error.h"
#include "core/sequence.h"
#include "prep/import.h"

namespace {

std::string ScratchFile(const char* suffix) {
  static const std::string base = "/tmp/dsag-fuzz-import-" + std::to_string(getpid());
  return base + suffix;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace dsag;
  if (size < 1) return 0;
  prep::ImportOptions options;
  options.source = data[0] % 3 == 0 ? "amass" : data[0] % 3 == 1 ? "humanact12" : "h36m";
  options.in = ScratchFile(options.source == "humanact12" ? ".pkl" : ".npz");
  options.up = options.source == "amass" ? "z" : ((data[0] >> 2) % 2 ? "auto" : "y");
  if (std::FILE* f = std::fopen(options.in.c_str(), "wb")) {
    std::fwrite(data + 1, 1, size - 1, f);
    std::fclose(f);
  } else {
    std::abort();
  }
  std::unique_ptr<prep::ImportSource> source;
  try {
    source = options.source == "amass"        ? prep::MakeAmassSource(options)
             : options.source == "humanact12" ? prep::MakeHumanAct12Source(options)
                                              : prep::MakeH36mSource(options);
  } catch (const core::InputError&) {
    std::remove(options.in.c_str());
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
  std::remove(options.in.c_str());
  return 0;
}
