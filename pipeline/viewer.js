// Point-cloud viewer of an edit run: one canvas per cloud, one shared camera (drag to turn, wheel
// to zoom, double-click to reset). No library and no network: points are splatted into a
// z-buffered ImageData, which any browser draws without WebGL. DATA is set by pipeline/viewer.py.
(function () {
  "use strict";
  var SPLAT = 2; // splat half-size in pixels
  var camera = { azimuth: 0.6, elevation: 0.35, zoom: 1.0 };
  var initial = { azimuth: camera.azimuth, elevation: camera.elevation, zoom: camera.zoom };
  var panels = [];

  function decode(base64, Type) {
    var bytes = atob(base64), buffer = new Uint8Array(bytes.length);
    for (var i = 0; i < bytes.length; i++) buffer[i] = bytes.charCodeAt(i);
    return new Type(buffer.buffer);
  }

  function swatch(rgb) {
    return "rgb(" + rgb[0] + "," + rgb[1] + "," + rgb[2] + ")";
  }

  function buildLegend() {
    var legend = document.getElementById("legend");
    DATA.legend.forEach(function (entry) {
      var item = document.createElement("span");
      item.className = "item";
      var box = document.createElement("span");
      box.className = "swatch";
      box.style.background = swatch(entry.color);
      item.appendChild(box);
      item.appendChild(document.createTextNode(entry.label));
      legend.appendChild(item);
    });
  }

  function buildPanels() {
    var grid = document.getElementById("grid");
    DATA.clouds.forEach(function (cloud) {
      var panel = document.createElement("div");
      panel.className = "panel" + (cloud.kind === "example" ? " example" : "");
      var title = document.createElement("div");
      title.className = "title";
      title.textContent = cloud.title;
      var canvas = document.createElement("canvas");
      canvas.width = DATA.canvas;
      canvas.height = DATA.canvas;
      var info = document.createElement("div");
      info.className = "info";
      info.textContent = cloud.info;
      panel.appendChild(title);
      panel.appendChild(canvas);
      panel.appendChild(info);
      grid.appendChild(panel);
      var xyz = decode(cloud.points, Int16Array), part = decode(cloud.parts, Uint16Array);
      var n = part.length, colors = new Uint32Array(n);
      for (var i = 0; i < n; i++) {
        var c = cloud.palette[part[i]];
        colors[i] = (255 << 24) | (c[2] << 16) | (c[1] << 8) | c[0];
      }
      panels.push({ canvas: canvas, context: canvas.getContext("2d"), xyz: xyz, colors: colors, n: n,
                    scale: cloud.scale });
      attach(canvas);
    });
  }

  function draw(panel) {
    var size = panel.canvas.width, image = panel.context.createImageData(size, size);
    var pixels = new Uint32Array(image.data.buffer), depth = new Float32Array(size * size);
    pixels.fill(0xffffffff);
    depth.fill(Infinity);
    var ca = Math.cos(camera.azimuth), sa = Math.sin(camera.azimuth);
    var ce = Math.cos(camera.elevation), se = Math.sin(camera.elevation);
    var f = 0.42 * size * camera.zoom, half = size / 2, xyz = panel.xyz, s = panel.scale;
    for (var i = 0; i < panel.n; i++) {
      var x = xyz[3 * i] * s, y = xyz[3 * i + 1] * s, z = xyz[3 * i + 2] * s;
      var rx = ca * x - sa * z, rz = sa * x + ca * z; // turn about the up axis (y)
      var ry = ce * y - se * rz, d = -(se * y + ce * rz); // tilt; d = depth along the view, nearer smaller
      var u = Math.round(half + f * rx), v = Math.round(half - f * ry);
      var shade = Math.max(0.55, Math.min(1.0, 0.8 - 0.35 * d));
      var c = panel.colors[i];
      var rgb = (255 << 24) | (Math.round(((c >> 16) & 255) * shade) << 16) |
        (Math.round(((c >> 8) & 255) * shade) << 8) | Math.round((c & 255) * shade);
      for (var dv = -SPLAT + 1; dv < SPLAT; dv++) {
        var row = v + dv;
        if (row < 0 || row >= size) continue;
        for (var du = -SPLAT + 1; du < SPLAT; du++) {
          var col = u + du;
          if (col < 0 || col >= size) continue;
          var k = row * size + col;
          if (d < depth[k]) { depth[k] = d; pixels[k] = rgb; }
        }
      }
    }
    panel.context.putImageData(image, 0, 0);
  }

  function drawAll() {
    panels.forEach(draw);
  }

  var pending = false;
  function redraw() {
    if (pending) return;
    pending = true;
    requestAnimationFrame(function () { pending = false; drawAll(); });
  }

  function attach(canvas) {
    var last = null;
    canvas.addEventListener("pointerdown", function (e) { last = [e.clientX, e.clientY]; canvas.setPointerCapture(e.pointerId); });
    canvas.addEventListener("pointerup", function () { last = null; });
    canvas.addEventListener("pointermove", function (e) {
      if (!last) return;
      camera.azimuth += (e.clientX - last[0]) * 0.01;
      camera.elevation = Math.max(-1.5, Math.min(1.5, camera.elevation + (e.clientY - last[1]) * 0.01));
      last = [e.clientX, e.clientY];
      redraw();
    });
    canvas.addEventListener("wheel", function (e) {
      e.preventDefault();
      camera.zoom = Math.max(0.3, Math.min(5, camera.zoom * Math.exp(-e.deltaY * 0.001)));
      redraw();
    }, { passive: false });
    canvas.addEventListener("dblclick", function () {
      camera.azimuth = initial.azimuth; camera.elevation = initial.elevation; camera.zoom = initial.zoom;
      redraw();
    });
  }

  document.getElementById("heading").textContent = DATA.title;
  document.getElementById("summary").textContent = DATA.summary;
  buildLegend();
  buildPanels();
  drawAll();
  document.body.setAttribute("data-drawn", String(panels.length));
})();
