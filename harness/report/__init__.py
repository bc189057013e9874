"""Reports like the paper's: its Tables 1 to 5 and Figures 4 and 5 from results tables,
with the paper's values beside ours, as a Typst-built PDF and a self-contained interactive
HTML page (`python -m harness report -o NAME.pdf -o NAME.html`).

The results come through harness.results_query (shared with the regression check).
paper: the paper's numbers; tables: one function per paper table; figures: Figure 5's
data and its drawing for the PDF; render: Figure 4; bvhviz: a picture of a BVH level per
scene; setup_section: the setup section; study_section: the study's choices and runs;
table_model: tables as data and their number formats; contents: everything a report
shows, computed once; document: the Typst sources and the PDF; html_page: the page.
"""
