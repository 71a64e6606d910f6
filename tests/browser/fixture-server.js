// A stand-in for `coordinator serve` in the dashboard's fixture tests: `/` is the real
// dashboard file, `/api/v1/<view>` the JSON of fixtures/<set>/<view>.json. It can be stopped and
// started again on the same port, to show the page a coordinator that went away and came back.
"use strict";
const fs = require("fs");
const http = require("http");
const path = require("path");

const DASHBOARD = path.join(__dirname, "..", "..", "coordinator", "assets", "dashboard.html");
const VIEWS = new Set(["status", "workers", "failures", "histograms", "examples"]);

class FixtureServer {
  // `prefix` ("" or e.g. "/farm"): serve under a path prefix, as a reverse proxy would.
  constructor(set, prefix = "") {
    this.set = set;
    this.prefix = prefix;
    // A view answered with HTTP 500, to show the page a coordinator that is up but failing.
    this.failingView = null;
    this.port = 0;
    this.server = null;
    this.sockets = new Set();
  }

  handle(request, response) {
    const url = new URL(request.url, "http://fixture");
    if (!url.pathname.startsWith(this.prefix + "/")) {
      response.writeHead(404, { "Content-Type": "application/json" });
      return response.end(JSON.stringify({ code: "not_found", message: "no route " + url.pathname }));
    }
    url.pathname = url.pathname.slice(this.prefix.length);
    if (url.pathname === "/") {
      response.writeHead(200, { "Content-Type": "text/html; charset=utf-8" });
      return response.end(fs.readFileSync(DASHBOARD));
    }
    const view = url.pathname.startsWith("/api/v1/") ? url.pathname.slice("/api/v1/".length) : "";
    if (!VIEWS.has(view)) {
      response.writeHead(404, { "Content-Type": "application/json" });
      return response.end(JSON.stringify({ code: "not_found", message: "no route " + url.pathname }));
    }
    if (view === this.failingView) {
      response.writeHead(500, { "Content-Type": "application/json" });
      return response.end(JSON.stringify({ code: "internal", message: "internal error (details are in the log)" }));
    }
    response.writeHead(200, { "Content-Type": "application/json" });
    response.end(fs.readFileSync(path.join(__dirname, "fixtures", this.set, view + ".json")));
  }

  async start() {
    this.server = http.createServer((request, response) => this.handle(request, response));
    this.server.on("connection", socket => {
      this.sockets.add(socket);
      socket.on("close", () => this.sockets.delete(socket));
    });
    await new Promise((resolve, reject) => {
      this.server.once("error", reject);
      this.server.listen(this.port, "127.0.0.1", resolve);
    });
    this.port = this.server.address().port;
    return "http://127.0.0.1:" + this.port;
  }

  // Closes the listener and every open keep-alive connection, as a killed process would.
  async stop() {
    const closed = new Promise(resolve => this.server.close(resolve));
    for (const socket of this.sockets) socket.destroy();
    await closed;
  }
}

module.exports = { FixtureServer };
