// One Run* function per command. Each receives argv with argv[0] = the
// command's name and returns the process exit code (cli/common.h).
#pragma once

namespace dsag::cli {

int RunVersion(int argc, char** argv);
int RunInspect(int argc, char** argv);
int RunTopology(int argc, char** argv);
int RunValidate(int argc, char** argv);
int RunDemo(int argc, char** argv);
int RunSynth(int argc, char** argv);
int RunRefine(int argc, char** argv);
int RunRender(int argc, char** argv);
int RunMetrics(int argc, char** argv);
int RunPrep(int argc, char** argv);
int RunMerge(int argc, char** argv);
int RunCompare(int argc, char** argv);
int RunClassifier(int argc, char** argv);
int RunTrain(int argc, char** argv);
int RunGenerate(int argc, char** argv);
int RunExportModel(int argc, char** argv);
int RunExport(int argc, char** argv);
int RunImport(int argc, char** argv);

}  // namespace dsag::cli
