splatcast_add_bench(NAME render_gl_bench SOURCES render_gl_bench.cpp
  DEPS splatcast::render_gl splatcast::render splatcast::scene splatcast::avatar splatcast::synth
       splatcast::flame)
