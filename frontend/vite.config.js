import { defineConfig } from "vite";

// The API serves the built files from frontend/dist; `npm run dev` proxies the API on :8000.
export default defineConfig({
  build: { outDir: "dist", emptyOutDir: true },
  server: { proxy: { "/api": { target: "http://127.0.0.1:8000", ws: true } } },
});
