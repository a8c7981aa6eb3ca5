// A design input's slider: its label, a typed-value box, a "?" help and a native range
// input, in one component (app/ui/slider.py: NumberSlider). Its CSS is the component's
// stylesheet (from app.ui.theme); nothing typed is shown as HTML.
const NUMBER = /^[+-]?(\d+\.?\d*|\.\d+)(e[+-]?\d+)?$/i
export function render({ model, el }) {
  const head = document.createElement('div')
  head.className = 'vr-head'
  const title = document.createElement('span')
  title.className = 'vr-title'
  const box = document.createElement('input')
  Object.assign(box, {type: 'text', className: 'vr-box', inputMode: 'decimal',
                      autocomplete: 'off', spellcheck: false})
  const help = document.createElement('span')
  help.className = 'vr-help'
  help.textContent = '?'
  help.setAttribute('aria-hidden', 'true')
  const range = document.createElement('input')
  Object.assign(range, {type: 'range', className: 'vr-range'})
  range.setAttribute('data-vibring-label', '1')
  const tip = document.createElement('div')
  tip.className = 'vr-tip'
  tip.setAttribute('role', 'tooltip')
  tip.hidden = true
  const name = document.createElement('span')
  title.append(name, help)
  head.append(title, box)
  el.append(head, range, tip)

  const digits = () => {  // '0.00[0000]': 2 decimals, up to 4 more where the value has them
    const m = /^0\.?(0*)(?:\[(0*)\])?$/.exec(model.format || '')
    return m ? [m[1].length, (m[2] || '').length] : [2, 4]
  }
  const text = (v) => {
    if (v === null || v === undefined || !Number.isFinite(v)) return ''
    const [fixed, extra] = digits()
    let s = v.toFixed(fixed + extra)
    if (s.includes('.')) {
      let [whole, part] = s.split('.')
      part = part.replace(/0+$/, '').padEnd(fixed, '0')
      s = part ? `${whole}.${part}` : whole
    }
    return s
  }
  const aria = (v) => {
    range.setAttribute('aria-valuenow', String(v))
    range.setAttribute('aria-valuemin', String(model.start))
    range.setAttribute('aria-valuemax', String(model.end))
    range.setAttribute('aria-valuetext', text(v))
  }
  const showValue = () => {
    const v = model.value
    box.value = text(v)
    if (v !== null && Number.isFinite(v)) range.value = String(v)
    aria(v)
  }
  const show = () => {
    name.textContent = `${model.label}:`
    range.min = String(model.start)
    range.max = String(model.end)
    range.step = String(model.step)
    for (const e of [box, range]) {
      e.setAttribute('aria-label', model.label)
      e.setAttribute('aria-description', model.description)
      e.disabled = model.disabled
    }
    if (!tip.hidden) tip.textContent = model.description
    showValue()
  }
  // The help: on hover of the "?", and on keyboard focus until the first key that works it.
  const place = (anchor) => {
    const r = anchor.getBoundingClientRect()
    tip.style.left = `${Math.max(4, r.left)}px`
    tip.style.top = `${r.bottom + 4}px`
  }
  // Its text is in the page only while it shows (readers have it as the description).
  const showTip = (anchor) => { tip.textContent = model.description; place(anchor); tip.hidden = false }
  const hideTip = () => { tip.hidden = true; tip.textContent = '' }
  help.addEventListener('mouseenter', () => showTip(head))
  help.addEventListener('mouseleave', hideTip)
  help.addEventListener('click', () => tip.hidden ? showTip(head) : hideTip())
  for (const e of [box, range]) {
    e.addEventListener('focus', () => { if (e.matches(':focus-visible')) showTip(range) })
    e.addEventListener('blur', hideTip)
    e.addEventListener('keydown', (ev) => { if (ev.key !== 'Tab' && ev.key !== 'Shift') hideTip() })
  }
  range.addEventListener('input', () => {
    const v = Number(range.value)
    box.value = text(v)
    aria(v)
    model.value = v
  })
  const commit = () => {
    const typed = box.value.trim()
    if (NUMBER.test(typed) && Number.isFinite(Number(typed))) {
      const v = Number(typed)
      if (v === model.value) { showValue(); return }
      model.value = v
      if (Number(typed) >= model.start && Number(typed) <= model.end) range.value = String(v)
      aria(v)
    } else {
      model.send_msg({typed: box.value})
    }
  }
  box.addEventListener('keydown', (ev) => { if (ev.key === 'Enter') commit() })
  box.addEventListener('change', commit)
  model.on('value', showValue)
  model.on(['label', 'start', 'end', 'step', 'format', 'description', 'disabled'], show)
  show()
}
