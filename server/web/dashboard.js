// magbrush dashboard: live refresh. A page whose <body> has data-refresh-ms fetches itself
// again at that interval and swaps in the parts marked data-live (matched by id): progress
// bars, counts, tables. A failed fetch shows its reason in #refresh-error and retries; a page
// whose new version has no data-refresh-ms (everything finished) stops refreshing.
"use strict";

(function () {
  const body = document.body;
  const interval = Number(body.dataset.refreshMs || 0);
  if (!(interval > 0)) return;
  const banner = document.getElementById("refresh-error");

  function showError(text) {
    if (!banner) return;
    banner.textContent = text;
    banner.hidden = text === "";
  }

  async function refresh() {
    let next = interval;
    try {
      const reply = await fetch(window.location.href, {
        headers: { Accept: "text/html" },
        cache: "no-store",
      });
      const text = await reply.text();
      const doc = new DOMParser().parseFromString(text, "text/html");
      if (!reply.ok && !doc.querySelector("main")) {
        throw new Error("HTTP " + reply.status);
      }
      for (const part of document.querySelectorAll("[data-live]")) {
        const fresh = doc.getElementById(part.id);
        if (fresh) part.replaceWith(document.importNode(fresh, true));
      }
      showError("");
      if (!doc.body || !doc.body.dataset.refreshMs) next = 0;
    } catch (err) {
      showError("Could not refresh this page from the server: " + err.message +
        " (retrying; the numbers shown may be old)");
    }
    if (next > 0) window.setTimeout(refresh, next);
  }

  window.setTimeout(refresh, interval);
})();
