"""The page-side script and style sheet of the dashboard: keyboard use of the tab headers, the undo/redo shortcuts,
and the layout on narrow screens.

* **Tab headers.** Bokeh's ``Tabs`` headers react to the mouse only (and, in Panel's tabs, are not in the Tab
  order). The script puts them in it (``tabIndex = 0``) and, with one ``keydown`` listener on the page, makes
  Enter/Space open the focused header's tab and the arrow keys,
  Home and End move to (and open) the neighbouring, first and last tab, as WAI-ARIA's tabs pattern does; it also
  marks the headers ``role="tab"`` with ``aria-selected``.
* **Ctrl+Z / Ctrl+Shift+Z (Ctrl+Y)** press the header's undo/redo buttons, except in a text box (where they undo
  typing).
* **Narrow screens.** Under 1100 px the sidebar is 310 px wide (the main area keeps ≥ 560 px down to 870 px); under
  860 px it starts collapsed and opens over the main area (the ☰ button of the template toggles it), so the main
  area keeps the whole width.

Attached to the session's document as a ``document_ready`` callback (:func:`attach_page_script`): no extra model
on the page, nothing sent after the first render.
"""

from __future__ import annotations

from typing import Any

__all__ = ["NARROW_CSS", "PAGE_JS", "attach_page_script"]

NARROW_BREAK_PX = 860
"""Below this width the sidebar starts collapsed and opens over the main area."""

NARROW_CSS = f"""
@media (max-width: 1100px) {{
  #content > #sidebar:not(.hidden) {{ width: 310px; min-width: 310px; padding: 10px 2px 10px 0; }}
  #main {{ padding: 6px; }}
}}
@media (max-width: {NARROW_BREAK_PX}px) {{
  #content {{ position: relative; }}
  #content > #sidebar:not(.gv-ready) {{ width: 0; min-width: 0; padding: 0; border: 0; overflow: hidden; }}
  #content > #sidebar:not(.hidden) {{ position: absolute; top: 0; bottom: 0; left: 0; z-index: 30;
    width: min(340px, 92vw); min-width: 0; background: var(--background-color, #fff);
    box-shadow: 4px 0 18px rgba(0, 0, 0, 0.28); }}
}}
.bk-tab:focus-visible {{ outline: 2px solid #0072B5; outline-offset: -2px; }}
"""

PAGE_JS = f"""
if (window.__gearvizPage) return;
window.__gearvizPage = true;
const findDeep = (root, sel) => {{
  const e = root.querySelector(sel); if (e) return e;
  for (const el of root.querySelectorAll('*')) if (el.shadowRoot) {{ const r = findDeep(el.shadowRoot, sel); if (r) return r; }}
  return null; }};
const sidebar = document.getElementById('sidebar');
if (sidebar) {{
  if (window.matchMedia('(max-width: {NARROW_BREAK_PX}px)').matches && typeof closeNav === 'function') closeNav();
  sidebar.classList.add('gv-ready');
}}
const headers = (tab) => Array.from(tab.parentNode.children).filter((e) => e.classList.contains('bk-tab'));
let watched = null;
const mark = () => {{
  const any = findDeep(document, '.bk-tab'); if (!any) return;
  // the headers are laid out by grid area, so their place in the DOM decides only the Tab order: first
  const hdr = any.closest('.bk-header'); const root = hdr && hdr.parentNode;
  if (root) {{
    const first = Array.from(root.children).find((c) => c.tagName !== 'STYLE' && c.tagName !== 'LINK');
    if (first && first !== hdr) {{
      const act = root.activeElement; root.insertBefore(hdr, first); if (act && hdr.contains(act)) act.focus(); }}
    if (watched !== root) {{ watched = root; new MutationObserver(() => mark()).observe(root, {{childList: true}}); }}
  }}
  any.parentNode.setAttribute('role', 'tablist');
  for (const h of headers(any)) {{
    if (h.tabIndex !== 0) h.tabIndex = 0;
    h.setAttribute('role', 'tab');
    h.setAttribute('aria-selected', h.classList.contains('bk-active') ? 'true' : 'false'); }} }};
const names = {{first: 'first stop (all)', previous: 'previous condition', pause: 'pause', play: 'play through the conditions',
  next: 'next condition', last: 'last condition'}};
const label = () => {{
  const p = findDeep(document, '.gv-player'); const root = p && (p.shadowRoot || p); if (!root) return;
  for (const [cls, text] of Object.entries(names)) {{
    const b = findDeep(root, 'button.' + cls); if (b && !b.title) {{ b.title = text; b.setAttribute('aria-label', text); }} }} }};
const titles = {{'.gv-undo': 'Undo the last accepted change of the scenario (Ctrl+Z)',
  '.gv-redo': 'Redo the change you undid (Ctrl+Shift+Z)'}};
for (const [sel, text] of Object.entries(titles)) {{
  const host = findDeep(document, sel); const b = host && findDeep(host.shadowRoot || host, 'button');
  if (b) {{ b.title = text; b.setAttribute('aria-label', text); }} }}
mark(); label();
document.addEventListener('click', () => setTimeout(mark, 0), true);
document.addEventListener('keydown', (ev) => {{
  const path = ev.composedPath();
  const tab = path.find((e) => e.classList && e.classList.contains('bk-tab'));
  if (tab && !ev.ctrlKey && !ev.altKey && !ev.metaKey) {{
    const all = headers(tab); const i = all.indexOf(tab); let j = null;
    if (ev.key === 'Enter' || ev.key === ' ') j = i;
    else if (ev.key === 'ArrowRight' || ev.key === 'ArrowDown') j = (i + 1) % all.length;
    else if (ev.key === 'ArrowLeft' || ev.key === 'ArrowUp') j = (i - 1 + all.length) % all.length;
    else if (ev.key === 'Home') j = 0;
    else if (ev.key === 'End') j = all.length - 1;
    if (j === null) return;
    ev.preventDefault(); all[j].click(); all[j].focus();
    // a tab built when first shown re-renders the tabs, and the focus falls back to the page: give it back to the
    // header for up to 20 s, unless the user has moved on
    const refocus = () => {{ mark(); const t = findDeep(document, '.bk-tab'); if (!t) return;
      const now = headers(t)[j]; const a = document.activeElement;
      if (now && (a === document.body || a === null) ) now.focus(); }};
    let n = 0; const iv = setInterval(() => {{ refocus(); if (++n > 100) clearInterval(iv); }}, 200);
    return;
  }}
  if ((ev.ctrlKey || ev.metaKey) && !ev.altKey && ['z', 'Z', 'y', 'Y'].includes(ev.key)) {{
    const t = path[0];
    if (t && (t.tagName === 'INPUT' || t.tagName === 'TEXTAREA' || t.isContentEditable)) return;
    const redo = ev.shiftKey || ev.key === 'y' || ev.key === 'Y';
    const host = findDeep(document, redo ? '.gv-redo' : '.gv-undo');
    const btn = host && findDeep(host.shadowRoot || host, 'button');
    if (btn && !btn.disabled) {{ ev.preventDefault(); btn.click(); }}
  }}
}});
"""


def attach_page_script(doc: Any) -> bool:
    """Run :data:`PAGE_JS` once the page's Bokeh document is ready (Bokeh's ``document_ready`` event), if the
    ``page_script`` entry of :mod:`gearviz.ui.compat` is applied (Vanilla's page and BokehJS's class names as the
    script expects them); whether it was attached. Without it the page is Panel's own: mouse-only tab headers,
    and on a narrow screen the sidebar open over the main area (the ☰ button still closes it)."""
    from bokeh.models import CustomJS

    from .compat import page_script_allowed

    if not page_script_allowed():
        return False
    doc.js_on_event("document_ready", CustomJS(code=PAGE_JS))
    return True
