// Face Cap frame assembly (/W, /HR, /HRQ, /HT, /ELR, /ERR over many datagrams, §1.1).
#define SPLATCAST_FUZZ_PROTOCOL osc::Protocol::kFaceCap
#include "mocap_decoder_fuzzer.inc"
