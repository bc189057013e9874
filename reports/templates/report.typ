// The look of a widebvh report. harness/report/document.py writes main.typ beside a copy
// of this file (reports/generated/NAME/); main.typ imports it and holds only content.

// The best of a category (or a table's reference), as the paper prints it: bold.
#let best(body) = strong(body)
// A value to worry about, as the paper prints it: bold red.
#let alarm(body) = text(fill: rgb("#c0262d"), weight: "bold", body)
// The paper's rows, beside ours.
#let paper(body) = text(fill: luma(35%), style: "italic", body)

// A table of numbers: `labels` leading text columns at their natural width, left-aligned;
// the number columns share the rest of the line, right-aligned (long headers wrap there).
#let results-table(columns: 1, labels: 1, ..cells) = table(
  columns: (auto,) * labels + (1fr,) * (columns - labels),
  align: (column, row) => if column < labels { left + horizon } else { right + horizon },
  stroke: none,
  inset: (x: 4pt, y: 2.6pt),
  table.hline(stroke: 0.8pt),
  ..cells,
  table.hline(stroke: 0.8pt),
)

// A render or picture with its label below, or a framed note (`missing`) where there is none.
#let picture(path, label, missing: "no render") = block(width: 100%, breakable: false, {
  if path == none { rect(width: 100%, height: 3.2cm, stroke: 0.5pt + luma(60%), align(center + horizon, missing)) }
  else { image(path, width: 100%) }
  align(center, text(8pt, label))
})

#let report(title: "", subtitle: "", body) = {
  set document(title: title, date: none)  // the same results give the same PDF
  set page(paper: "a4", margin: (x: 1.5cm, y: 1.7cm), numbering: "1")
  set text(font: "Libertinus Serif", size: 10pt)
  set heading(numbering: "1.")
  set par(justify: true)
  show table: set text(size: 7.5pt)
  show table: set par(justify: false)
  show figure.caption: set text(size: 8.5pt)
  show figure.caption: set align(left)
  // A long table breaks across pages: its caption goes first, as a heading would.
  show figure.where(kind: table): set figure.caption(position: top)
  show figure: set block(breakable: true)
  align(center, text(16pt, weight: "bold", title))
  align(center, text(10pt, subtitle))
  body
}
