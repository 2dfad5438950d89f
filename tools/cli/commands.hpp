#pragma once
// The subcommands of the gestalt CLI, one translation unit each (cmd_*.cpp, eval_shapes.cpp).
namespace gestalt::cli {
class Args;
int cmd_calibrate(int argc, char** argv);
int cmd_eval(int argc, char** argv);
int cmd_info(int argc, char** argv);
int cmd_segment(int argc, char** argv);
int cmd_shapes(int argc, char** argv);
int cmd_synth(int argc, char** argv);
int cmd_train(int argc, char** argv);
/// gestalt eval --stage shapes (eval_shapes.cpp), given cmd_eval's parsed options.
int eval_shapes(const Args& a);
}  // namespace gestalt::cli
