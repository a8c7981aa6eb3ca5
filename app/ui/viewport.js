// Reports the browser window's width and the page's first paint (app/ui/viewport.py:
// Viewport); on a narrow window it collapses the template's sidebar.
export function render({ model }) {
  const narrow = () => window.innerWidth < model.narrow_below
  const report = () => {
    model.width = window.innerWidth
    // For tests and snapshots: the page has measured itself (its layout may follow).
    document.documentElement.setAttribute('data-vibring-width', String(window.innerWidth))
  }
  // The template's sidebar starts open; on a phone it would cover the plots.
  const sidebar = document.getElementById('sidebar')
  const toggle = document.getElementById('sidebar-toggle')
  if (narrow() && sidebar && sidebar.classList.contains('show')) {
    sidebar.classList.remove('show')
    if (toggle) toggle.setAttribute('aria-expanded', 'false')
  }
  report()
  // A frame after the first one has begun: the page is painted, and what follows the first
  // paint may come (a hidden tab paints nothing: it comes when shown, or after 3 s at most).
  const painted = () => { if (!model.painted) model.painted = true }
  requestAnimationFrame(() => requestAnimationFrame(painted))
  setTimeout(painted, 3000)
  let was = narrow(), timer = null
  const resized = () => {
    clearTimeout(timer)
    timer = setTimeout(() => { if (narrow() !== was) { was = narrow(); report() } }, 250)
  }
  window.addEventListener('resize', resized)
  model.on('remove', () => window.removeEventListener('resize', resized))
  const el = document.createElement('div')
  el.setAttribute('aria-hidden', 'true')
  return el
}
