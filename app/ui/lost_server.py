"""A page that loses its server says so, and stops offering inputs beside stale results.

After the server process died (``kill -9`` of a backend) a tab kept the κ just typed (0.40)
beside results for κ 0.7, with no notice. BokehJS raises its public ``connection_lost``
document event when the socket closes; this script covers the page with a notice and a
reload button, so nothing typed afterwards looks computed. The server never rebuilds the
closed session (:mod:`app.serve.websocket`), so a reload is the way back.
"""

from __future__ import annotations

from bokeh.models import CustomJS

NOTICE = """
if (!document.getElementById('vr-lost')) {
  const veil = document.createElement('div')
  veil.id = 'vr-lost'
  veil.setAttribute('role', 'alertdialog')
  veil.setAttribute('aria-labelledby', 'vr-lost-title')
  veil.style.cssText = 'position:fixed;inset:0;z-index:100000;display:flex;' +
    'align-items:center;justify-content:center;background:rgba(255,255,255,0.93);' +
    'font-family:"DejaVu Sans",sans-serif'
  const box = document.createElement('div')
  box.style.cssText = 'max-width:28em;padding:1.5em;border:2px solid #b00020;' +
    'border-radius:6px;background:#fff;box-shadow:0 2px 12px rgba(0,0,0,.2)'
  const title = document.createElement('h2')
  title.id = 'vr-lost-title'
  title.textContent = 'The explorer lost its server'
  title.style.cssText = 'margin:0 0 .5em;font-size:1.2em;color:#b00020'
  const text = document.createElement('p')
  text.textContent = 'The results on this page are from before the connection was lost and ' +
    'may not match the inputs; nothing changed now is computed. Reload to start again ' +
    '(a link to this design is in the address bar).'
  const button = document.createElement('button')
  button.textContent = 'Reload the page'
  button.style.cssText = 'font-size:1em;padding:.4em 1em'
  button.onclick = () => window.location.reload()
  box.append(title, text, button)
  veil.append(box)
  document.body.append(veil)
  button.focus()
}
"""


def install_lost_server_notice(doc) -> None:
    """Cover ``doc``'s page with :data:`NOTICE` once its connection is lost (no-op without a
    document)."""
    if doc is not None:
        doc.js_on_event("connection_lost", CustomJS(code=NOTICE))
