/// <reference types="vitest/config" />
import { defineConfig } from "vite";

// The dev server proxies the service (run `shocklab serve --port 8000` beside it).
const service = process.env.SHOCKLAB_URL ?? "http://127.0.0.1:8000";
const proxied = ["/api", "/replay", "/healthz", "/readyz", "/docs", "/openapi.json"];

export default defineConfig({
  base: "/",
  build: {
    outDir: "dist",
    emptyOutDir: true,
    target: "es2022",
    sourcemap: true,
    // No inline <script>: the service serves the page with script-src 'self'.
    modulePreload: { polyfill: false },
  },
  server: {
    proxy: Object.fromEntries(proxied.map((p) => [p, { target: service, changeOrigin: false }])),
  },
  test: {
    include: ["tests/**/*.test.ts"],
    environment: "node",
  },
});
