// The frame server's WebSocket protocol, version 1, for the pages (vision/serve/stream_protocol.py
// is the reference; docs/frame_server.md describes it).
"use strict";

const HV = (() => {
  const MAGIC = "HVWS";
  const VERSION = 1;
  const HEADER = 28;
  const TYPES = { 1: "hello", 2: "frame", 3: "raw_jpeg", 4: "raw_png", 5: "index", 6: "painted", 7: "reply" };
  const JSON_TYPES = new Set(["hello", "frame", "reply"]);
  const utf8 = new TextDecoder();

  function parse(buffer) {
    const view = new DataView(buffer);
    if (buffer.byteLength < HEADER) throw new Error("short message");
    const magic = String.fromCharCode(...new Uint8Array(buffer, 0, 4));
    if (magic !== MAGIC) throw new Error(`not a frame-server message (${magic})`);
    const version = view.getUint8(4);
    if (version !== VERSION) throw new Error(`protocol version ${version}; this page speaks ${VERSION}`);
    const type = TYPES[view.getUint8(5)];
    const sequence = Number(view.getBigUint64(8, true));
    const timestampNs = view.getBigInt64(16, true);
    const length = view.getUint32(24, true);
    if (length !== buffer.byteLength - HEADER) throw new Error("length does not match");
    const bytes = new Uint8Array(buffer, HEADER, length);
    const payload = JSON_TYPES.has(type) ? JSON.parse(utf8.decode(bytes)) : bytes;
    return { type, sequence, timestampNs, payload };
  }

  async function inflateIndex(bytes) {
    const view = new DataView(bytes.buffer, bytes.byteOffset, 4);
    const width = view.getUint16(0, true), height = view.getUint16(2, true);
    const stream = new Blob([bytes.subarray(4)]).stream().pipeThrough(new DecompressionStream("deflate"));
    const masks = new Uint8Array(await new Response(stream).arrayBuffer());
    return { width, height, masks };
  }

  function drawIndex(canvas, index, palette, highlight) {
    // highlight: a class bit mask to show alone (others dimmed), or 0 for every class
    canvas.width = index.width;
    canvas.height = index.height;
    const ctx = canvas.getContext("2d");
    const image = ctx.createImageData(index.width, index.height);
    const out = image.data;
    for (let i = 0, n = index.masks.length; i < n; i++) {
      const m = index.masks[i];
      const rgb = palette[m];
      const dim = highlight && !(m & highlight);
      out[4 * i] = dim ? rgb[0] >> 2 : rgb[0];
      out[4 * i + 1] = dim ? rgb[1] >> 2 : rgb[1];
      out[4 * i + 2] = dim ? rgb[2] >> 2 : rgb[2];
      out[4 * i + 3] = 255;
    }
    ctx.putImageData(image, 0, 0);
  }

  async function drawPicture(canvas, bytes, mime) {
    const bitmap = await createImageBitmap(new Blob([bytes], { type: mime }));
    canvas.width = bitmap.width;
    canvas.height = bitmap.height;
    canvas.getContext("2d").drawImage(bitmap, 0, 0);
    bitmap.close();
  }

  class Connection {
    // One WebSocket to the server: handlers per message type, requests answered by id.
    constructor(handlers, onState) {
      this.handlers = handlers;
      this.onState = onState || (() => {});
      this.pending = new Map();
      this.nextId = 1;
      const scheme = location.protocol === "https:" ? "wss" : "ws";
      this.ws = new WebSocket(`${scheme}://${location.host}/ws${location.search}`);
      this.ws.binaryType = "arraybuffer";
      this.ws.onopen = () => this.onState("connected");
      this.ws.onclose = (e) => this.onState(`disconnected (${e.code}${e.reason ? ": " + e.reason : ""})`);
      this.ws.onmessage = (event) => this._receive(event.data);
    }
    _receive(data) {
      let message;
      try { message = parse(data); } catch (error) { this.onState(`bad message: ${error.message}`); return; }
      if (message.type === "reply" && this.pending.has(message.payload.id)) {
        const resolve = this.pending.get(message.payload.id);
        this.pending.delete(message.payload.id);
        resolve(message.payload);
      }
      const handler = this.handlers[message.type];
      if (handler) handler(message);
    }
    request(body) {
      const id = this.nextId++;
      return new Promise((resolve) => {
        this.pending.set(id, resolve);
        this.ws.send(JSON.stringify({ ...body, id }));
      });
    }
    close() { this.ws.close(1000, "quit"); }
  }

  function canvasPoint(canvas, event, frameSize) {
    // The camera-frame pixel under the pointer, whatever size the canvas is shown at.
    // (the image is the canvas's content box: its border is not part of the frame)
    const box = canvas.getBoundingClientRect();
    const left = box.left + canvas.clientLeft, top = box.top + canvas.clientTop;
    const x = Math.floor(((event.clientX - left) / canvas.clientWidth) * frameSize[0]);
    const y = Math.floor(((event.clientY - top) / canvas.clientHeight) * frameSize[1]);
    return [Math.min(Math.max(x, 0), frameSize[0] - 1), Math.min(Math.max(y, 0), frameSize[1] - 1)];
  }

  return { parse, inflateIndex, drawIndex, drawPicture, Connection, canvasPoint };
})();
