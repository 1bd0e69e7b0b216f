// facerig report viewer: start-up (a classic script, so that it also runs from file://).
//
// Over http(s) the page is ordinary ES modules: viewer/report.js, and three.js through the
// import map of report.html; files (.glb, error tables) are fetched.
// From disk (file://) browsers refuse module scripts and fetch(), so viewer/offline.js (a
// classic script written beside this one) carries the same module sources and files; the
// modules are loaded from blob: URLs with their import specifiers resolved by the same import
// map, and files are decoded from base64.
(function () {
  'use strict';

  function fail(message) {
    window.facerigBootError = message;
    const el = document.getElementById('status');
    if (el) {
      el.textContent = 'viewer error: ' + message;
      el.classList.add('error');
    }
    console.error('facerig viewer: ' + message);
  }

  function importMap() {
    const el = document.querySelector('script[type="importmap"]');
    return el ? JSON.parse(el.textContent).imports : {};
  }

  // Document-relative path of a URL string relative to the document ('./a/b.js' -> 'a/b.js').
  function normalise(path) {
    const out = [];
    for (const part of path.split('/')) {
      if (part === '' || part === '.') continue;
      if (part === '..') out.pop();
      else out.push(part);
    }
    return out.join('/');
  }

  function dirname(path) {
    const i = path.lastIndexOf('/');
    return i < 0 ? '' : path.slice(0, i + 1);
  }

  // Resolves an import specifier of module `from` (document-relative) like the browser would
  // with the page's import map; null for a specifier outside the bundle.
  function resolve(spec, from, imports) {
    if (spec.startsWith('./') || spec.startsWith('../')) return normalise(dirname(from) + spec);
    if (Object.prototype.hasOwnProperty.call(imports, spec)) return normalise(imports[spec]);
    for (const key of Object.keys(imports)) {
      if (key.endsWith('/') && spec.startsWith(key)) {
        return normalise(imports[key] + spec.slice(key.length));
      }
    }
    return null;
  }

  function blobModules(modules, imports) {
    const urls = {};
    const loading = new Set();
    const pattern = /(\bfrom\s*|\bimport\s*\(?\s*)(['"])([^'"\n]+)\2/g;
    function url(path) {
      if (urls[path]) return urls[path];
      loading.add(path);
      const source = modules[path].replace(pattern, function (match, head, quote, spec) {
        const target = resolve(spec, path, imports);
        // Outside the bundle, or back to a module being prepared (three's doc comments name
        // their own file): left as written.
        if (target === null || !Object.prototype.hasOwnProperty.call(modules, target) ||
            loading.has(target)) return match;
        return head + quote + url(target) + quote;
      });
      loading.delete(path);
      urls[path] = URL.createObjectURL(new Blob([source], { type: 'text/javascript' }));
      return urls[path];
    }
    return url;
  }

  function base64ToArrayBuffer(text) {
    const bin = atob(text);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; ++i) bytes[i] = bin.charCodeAt(i);
    return bytes.buffer;
  }

  function start() {
    const data = window.FACERIG_VIEWER;
    if (!data || data.format !== 'facerig.viewer') {
      fail('viewer/data.js is missing or not a facerig.viewer file; write the report again');
      return;
    }
    if (location.protocol !== 'file:') {
      window.facerigReadFile = function (path) {
        const url = path.split('/').map(encodeURIComponent).join('/');
        return fetch(url).then(function (r) {
          if (!r.ok) throw new Error(path + ': HTTP ' + r.status);
          return r.arrayBuffer();
        });
      };
      import('./report.js').catch(function (e) { fail('could not load viewer/report.js: ' + e); });
      return;
    }
    const script = document.createElement('script');
    script.src = data.offline;
    script.onerror = function () { fail('could not load ' + data.offline + ' (opened from disk)'); };
    script.onload = function () {
      const offline = window.FACERIG_OFFLINE;
      if (!offline) {
        fail(data.offline + ' did not define the offline bundle; write the report again');
        return;
      }
      window.facerigReadFile = function (path) {
        const key = normalise(path);
        if (!Object.prototype.hasOwnProperty.call(offline.files, key)) {
          return Promise.reject(new Error(key + ' is not in ' + data.offline));
        }
        return Promise.resolve(base64ToArrayBuffer(offline.files[key]));
      };
      let entry;
      try {
        entry = blobModules(offline.modules, importMap())('viewer/report.js');
      } catch (e) {
        fail('could not prepare the modules: ' + e);
        return;
      }
      import(entry).catch(function (e) { fail('could not load viewer/report.js: ' + e); });
    };
    document.head.appendChild(script);
  }

  if (document.readyState === 'loading') document.addEventListener('DOMContentLoaded', start);
  else start();
})();
