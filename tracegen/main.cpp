// tracegen CLI: placeholder until the module lands.
#include <cstdio>
int main() { std::fprintf(stderr, "error: tracegen: not implemented yet\n"); return 2; }
