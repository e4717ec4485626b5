// VMC frame assembly (/VMC/Ext/Blend/Val + Apply, bones, split bundles, §2).
#define SPLATCAST_FUZZ_PROTOCOL osc::Protocol::kVmc
#include "mocap_decoder_fuzzer.inc"
