"""Reports like the paper's: its Tables 1 to 5 and Figures 4 and 5 from results tables,
with the paper's values beside ours, as a Typst-built PDF (`python -m harness report`).

data: loading results, the runs a table compares, MRays/s over views; paper: the paper's
numbers; tables: one function per paper table; figures: Figure 5; render: Figure 4;
bvhviz: a picture of a BVH level per scene; setup: the setup section; layout: tables as
data; document: the Typst sources and the PDF.
"""
