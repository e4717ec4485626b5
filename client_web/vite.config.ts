import { defineConfig } from 'vite';

// The page ships as normal files: index.html, assets/*.js and *.css, and the decoder worker as
// its own module script. splatcastd serves them itself, correctly on keep-alive and pipelined
// connections (src/transport, transport_test); the earlier single-file build only worked around
// libwebsockets 4.1's static mount answering a reused connection's second request with no body.
export default defineConfig({
  base: './',
  build: {
    target: 'es2022',
    outDir: 'dist',
    emptyOutDir: true,
    sourcemap: false,
    modulePreload: false,
    cssCodeSplit: false,
  },
  worker: { format: 'es' },
});
