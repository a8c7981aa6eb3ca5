// A file dropper that sends records in pieces (app/ui/dropper.py: RecordsDropper). Its CSS
// is the component's stylesheet (from app.ui.theme); file names are shown as text.
export function render({ model, el }) {
  const zone = document.createElement('div')
  zone.className = 'vr-zone'
  const hint = document.createElement('div')
  hint.textContent = 'Drop the records here, or choose them:'
  const row = document.createElement('div')
  row.className = 'vr-row'
  const input = document.createElement('input')
  Object.assign(input, {type: 'file', multiple: true})
  input.setAttribute('data-vr-chunked', '')
  const clear = document.createElement('button')
  clear.type = 'button'
  clear.textContent = 'Clear'
  const list = document.createElement('ul')
  list.className = 'vr-files'
  const note = document.createElement('div')
  note.className = 'vr-note'
  note.setAttribute('role', 'status')
  row.append(input, clear)
  zone.append(hint, row, list, note)
  el.append(zone)
  const mb = (n) => `${Math.round(n / 1048576)} MB`
  const show = () => {
    input.accept = model.accept
    input.setAttribute('aria-label', model.label)
    list.replaceChildren(...model.names.map((n) => {
      const li = document.createElement('li'); li.textContent = n; return li }))
    clear.disabled = model.names.length === 0
    if (model.refused) note.textContent = model.refused
  }
  let waiting = null
  model.on('received', () => { if (waiting) { const w = waiting; waiting = null; w() } })
  model.on(['names', 'accept', 'label', 'refused'], show)
  const answered = () => new Promise((ok, fail) => {
    waiting = ok
    setTimeout(() => { if (waiting === ok) { waiting = null; fail(new Error('no answer')) } },
               30000)
  })
  const piece = (blob) => new Promise((ok, fail) => {
    const reader = new FileReader()
    reader.onload = () => ok(String(reader.result).split(',', 2)[1] || '')
    reader.onerror = () => fail(reader.error)
    reader.readAsDataURL(blob)
  })
  let busy = false
  const take = async (files) => {
    files = Array.from(files || [])
    if (!files.length || busy) return
    const kept = model.names.filter((n) => !files.some((f) => f.name === n)).length
    const total = files.reduce((s, f) => s + f.size, 0)
    const big = files.find((f) => f.size > model.most_file_bytes)
    let why = ''
    if (kept + files.length > model.most_files)
      why = `at most ${model.most_files} records: nothing was sent`
    else if (big) why = `${big.name}: over ${mb(model.most_file_bytes)}: nothing was sent`
    else if (total > model.most_bytes) why = `over ${mb(model.most_bytes)} in all: nothing was sent`
    note.textContent = why
    if (why) return
    busy = true
    zone.setAttribute('aria-busy', 'true')
    try {
      for (const file of files) {
        const n = Math.max(1, Math.ceil(file.size / model.chunk_bytes))
        for (let i = 0; i < n; i++) {
          note.textContent = ''
          hint.textContent = `Sending ${file.name}: ${i + 1} of ${n}…`
          const data = await piece(file.slice(i * model.chunk_bytes, (i + 1) * model.chunk_bytes))
          const done = answered()
          model.send_msg({name: file.name, type: file.type || '', chunk: i + 1, total: n, data})
          await done
          if (model.refused) return
        }
      }
    } catch (err) {
      note.textContent = `sending stopped: ${err.message}`
    } finally {
      busy = false
      input.value = ''
      zone.removeAttribute('aria-busy')
      hint.textContent = 'Drop the records here, or choose them:'
    }
  }
  input.addEventListener('change', () => take(input.files))
  clear.addEventListener('click', () => { note.textContent = ''; model.send_msg({clear: true}) })
  zone.addEventListener('dragover', (ev) => { ev.preventDefault(); zone.classList.add('vr-over') })
  zone.addEventListener('dragleave', () => zone.classList.remove('vr-over'))
  zone.addEventListener('drop', (ev) => {
    ev.preventDefault()
    zone.classList.remove('vr-over')
    take(ev.dataTransfer && ev.dataTransfer.files)
  })
  show()
}
