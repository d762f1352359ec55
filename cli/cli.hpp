#pragma once
namespace bvhlab {
// The whole `bvhlab` command line; returns the exit code (0 ok, 1 a check failed,
// 2 bad input or usage). Never lets an exception escape.
int cli_main(int argc, char** argv);
}  // namespace bvhlab
