"""The page-side script and style sheet of the dashboard: keyboard use of the tab headers, a skip link, names for
icon-only controls, the undo/redo shortcuts, and the layout on narrow screens.

* **Tab headers.** Bokeh's ``Tabs`` headers react to the mouse only (and, in Panel's tabs, are not in the Tab
  order). The script puts them in it (``tabIndex = 0``) and, with one ``keydown`` listener on the page, makes
  Enter/Space open the focused header's tab and the arrow keys, Home and End move to (and open) the neighbouring,
  first and last tab, as WAI-ARIA's tabs pattern does; it also marks the headers ``role="tab"`` with
  ``aria-selected``. A tab built when first opened re-renders the headers and the focus falls back to the page: the
  header of the *last* key pressed gets it back (one pending refocus, not one per key, so a later key is never
  overridden by an earlier one), and a key pressed while the focus is on the page meanwhile acts on that header.
* **Skip link.** The first focusable element of the page is a "Skip to the tabs" link, shown only while it has
  the focus (WCAG 2.4.1, *bypass blocks*): Tab, Enter reach the tab headers instead of some forty presses through
  the sidebar.
* **Names.** Controls that show only an icon or sit beside a shared label get an ``aria-label`` (the spinners'
  arrows, the card toggles, the condition rows' name boxes and preset menus, the damping slider, the player's
  slider and buttons, check boxes beside their text, multiple choices and file inputs), applied when the page is
  ready, again after a click, a key or a tab's first build, and after the server's patches (new controls come with
  them).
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
.gv-skip {{ position: absolute; left: -10000px; top: 4px; z-index: 1000; padding: 6px 12px; background: #fff;
  color: #0072B5; font-weight: 600; border-radius: 4px; }}
.gv-skip:focus {{ left: 8px; outline: 2px solid #0072B5; }}
"""

PAGE_JS = f"""
if (window.__gearvizPage) return;
window.__gearvizPage = true;
const roots = (root, fn) => {{ fn(root);
  for (const el of root.querySelectorAll('*')) if (el.shadowRoot) roots(el.shadowRoot, fn); }};
const findDeep = (root, sel) => {{
  const e = root.querySelector(sel); if (e) return e;
  for (const el of root.querySelectorAll('*')) if (el.shadowRoot) {{ const r = findDeep(el.shadowRoot, sel); if (r) return r; }}
  return null; }};
const deepText = (n) => {{ let t = n.shadowRoot ? deepText(n.shadowRoot) : '';
  for (const c of n.childNodes)
    t += c.nodeType === 3 ? c.textContent : (c.nodeType === 1 && c.nodeName !== 'STYLE' ? deepText(c) : '');
  return t; }};
const sidebar = document.getElementById('sidebar');
if (sidebar) {{
  if (window.matchMedia('(max-width: {NARROW_BREAK_PX}px)').matches && typeof closeNav === 'function') closeNav();
  sidebar.classList.add('gv-ready');
}}
const headers = (tab) => Array.from(tab.parentNode.children).filter((e) => e.classList.contains('bk-tab'));
// the header of the last key pressed, to be given the focus back while a tab is built (until `until`)
let want = null, until = 0, iv = null;
const refocus = () => {{
  if (want === null) return;
  if (Date.now() > until) {{ want = null; return; }}
  const a = document.activeElement; if (a !== document.body && a !== null) return;    // the focus is still somewhere
  const t = findDeep(document, '.bk-tab'); const now = t && headers(t)[want]; if (now) now.focus(); }};
const keep = (j) => {{ want = j; until = Date.now() + 20000;
  if (!iv) iv = setInterval(() => {{ refocus(); if (want === null) {{ clearInterval(iv); iv = null; }} }}, 100); }};
let watched = null;
const mark = () => {{
  const any = findDeep(document, '.bk-tab'); if (!any) return;
  // the headers are laid out by grid area, so their place in the DOM decides only the Tab order: first
  const hdr = any.closest('.bk-header'); const root = hdr && hdr.parentNode;
  if (root) {{
    const first = Array.from(root.children).find((c) => c.tagName !== 'STYLE' && c.tagName !== 'LINK');
    if (first && first !== hdr) {{
      const act = root.activeElement; root.insertBefore(hdr, first); if (act && hdr.contains(act)) act.focus(); }}
    if (watched !== root) {{
      watched = root; new MutationObserver(() => {{ mark(); refocus(); later(); }}).observe(root, {{childList: true}}); }}
  }}
  any.parentNode.setAttribute('role', 'tablist');
  for (const h of headers(any)) {{
    if (h.tabIndex !== 0) h.tabIndex = 0;
    h.setAttribute('role', 'tab');
    h.setAttribute('aria-selected', h.classList.contains('bk-active') ? 'true' : 'false'); }} }};
// accessible names of controls without a text of their own: [host class, element, name (from the class's match),
// also as the tooltip]
const player = {{first: 'first stop (all)', previous: 'previous condition', pause: 'pause',
  play: 'play through the conditions', next: 'next condition', last: 'last condition'}};
const named = [
  [/gv-cond-name-(\\d+)/, 'input', (m) => 'name of condition ' + (+m[1] + 1), false],
  [/gv-cond-preset-(\\d+)/, 'select', (m) => 'reset condition ' + (+m[1] + 1) + ' to a preset level', false],
  [/gv-zeta-slider/, '.noUi-handle', () => 'mesh damping ratio ζ', false],
  [/gv-player\\b/, 'input', () => 'condition shown by the player', false],
  [/gv-undo/, 'button', () => 'Undo the last accepted change of the scenario (Ctrl+Z)', true],
  [/gv-redo/, 'button', () => 'Redo the change you undid (Ctrl+Shift+Z)', true]];
const setName = (el, text, title) => {{ if (el.getAttribute('aria-label') !== text) el.setAttribute('aria-label', text);
  if (title && !el.title) el.title = text; }};
const nameIn = (root) => {{
  const host = root.host; const cls = host ? String(host.className) : '';
  for (const [re, sel, name, tip] of named) {{ const m = cls.match(re);
    if (m) for (const el of root.querySelectorAll(sel)) setName(el, name(m), tip); }}
  if (/gv-player\\b/.test(cls)) for (const [c, text] of Object.entries(player)) {{
    const b = root.querySelector('button.' + c); if (b) setName(b, text, true); }}
  for (const b of root.querySelectorAll('button.bk-spin-btn')) {{
    const l = root.querySelector('label'); const what = l ? (l.firstChild && l.firstChild.textContent || '').trim() : '';
    setName(b, (what ? what + ': ' : '') + (b.classList.contains('bk-spin-btn-up') ? 'one more' : 'one less')); }}
  for (const b of root.querySelectorAll('button.card-header')) {{
    const row = b.querySelector('.card-header-row'); const text = row ? deepText(row).trim() : '';
    if (text) setName(b, text + ' (show or hide)'); }}
  // a checkbox beside its text, a multiple choice and a file input whose label is not tied to them
  const own = root.querySelector('label'); const ownText = own ? own.textContent.trim() : '';
  for (const c of root.querySelectorAll('input[type=checkbox]:not([aria-label])')) {{
    const t = c.nextElementSibling; if (t && t.textContent.trim()) setName(c, t.textContent.trim()); }}
  for (const c of root.querySelectorAll('.choices[role=combobox]:not([aria-label])')) if (ownText) setName(c, ownText);
  for (const f of root.querySelectorAll('input[type=file]:not([aria-label])')) {{
    const kinds = f.accept ? ' (' + f.accept.split(',').join(', ') + ')' : '';
    setName(f, ownText || ('choose ' + (f.multiple ? 'files' : 'a file') + kinds)); }} }};
const nameAll = () => roots(document, nameIn);
let t1 = null, t2 = null;
const later = () => {{ clearTimeout(t1); clearTimeout(t2); t1 = setTimeout(nameAll, 300); t2 = setTimeout(nameAll, 2000); }};
// the skip link: the page's first focusable element
const skip = document.createElement('a');
skip.href = '#'; skip.className = 'gv-skip'; skip.textContent = 'Skip to the tabs';
skip.addEventListener('click', (ev) => {{ ev.preventDefault(); mark();
  const t = findDeep(document, '.bk-tab.bk-active') || findDeep(document, '.bk-tab'); if (t) t.focus(); }});
document.body.insertBefore(skip, document.body.firstChild);
mark(); nameAll(); setTimeout(nameAll, 1000); setTimeout(nameAll, 4000);
document.addEventListener('click', () => {{ setTimeout(mark, 0); later(); }}, true);
// new controls come with the server's patches (a condition added, a section built after the first page): name them
// once the patches have arrived, at most every 400 ms while they keep coming
let t3 = null;
const doc = window.Bokeh && Bokeh.documents && Bokeh.documents[0];
if (doc && typeof doc.on_change === 'function')
  doc.on_change(() => {{ if (t3 === null) t3 = setTimeout(() => {{ t3 = null; mark(); nameAll(); }}, 400); }}, true);
document.addEventListener('mousedown', () => {{ want = null; }}, true);
document.addEventListener('focusin', (ev) => {{
  const t = ev.composedPath()[0]; if (t && t.getRootNode) nameIn(t.getRootNode()); }}, true);
document.addEventListener('keydown', (ev) => {{
  const path = ev.composedPath();
  let tab = path.find((e) => e.classList && e.classList.contains('bk-tab'));
  const lost = document.activeElement === document.body || document.activeElement === null;
  if (!tab && lost && want !== null) {{ const t = findDeep(document, '.bk-tab'); tab = t && headers(t)[want]; }}
  if (tab && !ev.ctrlKey && !ev.altKey && !ev.metaKey) {{
    const all = headers(tab); const i = all.indexOf(tab); let j = null;
    if (ev.key === 'Enter' || ev.key === ' ') j = i;
    else if (ev.key === 'ArrowRight' || ev.key === 'ArrowDown') j = (i + 1) % all.length;
    else if (ev.key === 'ArrowLeft' || ev.key === 'ArrowUp') j = (i - 1 + all.length) % all.length;
    else if (ev.key === 'Home') j = 0;
    else if (ev.key === 'End') j = all.length - 1;
    if (j === null) {{ want = null; return; }}
    ev.preventDefault(); all[j].click(); all[j].focus();
    keep(j);
    return;
  }}
  want = null; later();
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
    script expects them), preceded by the re-pull's buffers (``repull_buffers``) if that entry is; whether
    :data:`PAGE_JS` was attached. Without it the page is Panel's own: mouse-only tab headers, and on a narrow screen
    the sidebar open over the main area (the ☰ button still closes it). One callback, no extra model on the page."""
    from bokeh.models import CustomJS

    from ..compat import page_script_allowed, repull_buffers_allowed
    from ..compat.server_and_page import REPULL_JS

    code = (REPULL_JS if repull_buffers_allowed() else "") + (PAGE_JS if page_script_allowed() else "")
    if code:
        doc.js_on_event("document_ready", CustomJS(code=code))
    return page_script_allowed()
