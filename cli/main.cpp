#include "cli/cli.hpp"

int main(int argc, char** argv) { return bvhlab::cli_main(argc, argv); }
