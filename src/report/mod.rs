//! Charts and the report: A4 pages as SVG (text and embedded charts), the whole document as
//! one SVG, and a PDF with one page per report page, converted in-process with svg2pdf and
//! the embedded DejaVu Sans font (no system fonts: an empty font database would drop every
//! text node silently).

pub mod assemble;
pub mod charts;
pub mod sources;

pub use assemble::{assemble, EnvelopeFile, Inputs, Report, SimulationFiles};
pub use sources::{
    check_envelope_csv, check_simulation_files, folder_inputs, CsvPoint, FolderError, FolderInputs, Source,
};

use std::collections::HashMap;

use pdf_writer::{Content, Finish, Name, Pdf, Rect, Ref};
use svg2pdf::usvg;

/// Page width in SVG user units (2 × A4 in points).
pub const PAGE_W: f64 = 1190.0;
/// Page height.
pub const PAGE_H: f64 = 1684.0;

/// Escape text for SVG.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// One A4 page being laid out top to bottom.
#[derive(Debug, Clone, Default)]
pub struct Page {
    body: String,
    /// Current vertical position (user units).
    pub y: f64,
}

impl Page {
    /// An empty page with a running header.
    pub fn new(header: &str, number: usize) -> Self {
        let mut p = Page { body: String::new(), y: 90.0 };
        p.raw(&format!(
            "<text x=\"70\" y=\"50\" font-family=\"sans-serif\" font-size=\"18\" fill=\"#444\">{}</text>\
             <text x=\"{}\" y=\"50\" font-family=\"sans-serif\" font-size=\"18\" fill=\"#444\" text-anchor=\"end\">page {number}</text>\
             <line x1=\"70\" y1=\"62\" x2=\"{}\" y2=\"62\" stroke=\"#888\" stroke-width=\"1\"/>",
            esc(header),
            PAGE_W - 70.0,
            PAGE_W - 70.0
        ));
        p
    }

    /// Raw SVG.
    pub fn raw(&mut self, s: &str) {
        self.body.push_str(s);
    }

    /// A line of text at the current position.
    pub fn text(&mut self, size: f64, bold: bool, s: &str) {
        self.y += size * 1.35;
        let w = if bold { " font-weight=\"bold\"" } else { "" };
        self.raw(&format!(
            "<text x=\"70\" y=\"{:.1}\" font-family=\"sans-serif\" font-size=\"{size}\"{w}>{}</text>",
            self.y,
            esc(s)
        ));
    }

    /// A paragraph wrapped at about `chars` characters per line.
    pub fn para(&mut self, size: f64, s: &str) {
        let chars = (1050.0 / (size * 0.55)) as usize;
        let mut line = String::new();
        for word in s.split_whitespace() {
            if line.chars().count() + word.chars().count() + 1 > chars && !line.is_empty() {
                self.text(size, false, &line);
                line.clear();
            }
            if !line.is_empty() {
                line.push(' ');
            }
            line.push_str(word);
        }
        if !line.is_empty() {
            self.text(size, false, &line);
        }
        self.y += size * 0.5;
    }

    /// A table: header row and rows; column x offsets from the left margin.
    pub fn table(&mut self, size: f64, cols: &[f64], header: &[String], rows: &[Vec<String>]) {
        let row = |p: &mut Page, cells: &[String], bold: bool| {
            p.y += size * 1.4;
            for (c, x) in cells.iter().zip(cols) {
                let w = if bold { " font-weight=\"bold\"" } else { "" };
                p.raw(&format!(
                    "<text x=\"{:.1}\" y=\"{:.1}\" font-family=\"sans-serif\" font-size=\"{size}\"{w}>{}</text>",
                    70.0 + x,
                    p.y,
                    esc(c)
                ));
            }
        };
        row(self, header, true);
        self.raw(&format!(
            "<line x1=\"70\" y1=\"{:.1}\" x2=\"{}\" y2=\"{:.1}\" stroke=\"#000\" stroke-width=\"1\"/>",
            self.y + 5.0,
            PAGE_W - 70.0,
            self.y + 5.0
        ));
        for r in rows {
            row(self, r, false);
        }
        self.y += size;
    }

    /// Height a chart takes on a page with its spacing: three fit below a page's heading.
    pub const CHART_SLOT: f64 = (PAGE_H - 60.0 - 110.0) / 3.0;

    /// Embed a chart (an SVG document from [`charts`]), centred, sized so that three fit on a
    /// page ([`Page::CHART_SLOT`]).
    pub fn chart(&mut self, svg: &str) {
        let (w, h) = (charts::W as f64, charts::H as f64);
        let height = (Self::CHART_SLOT - 20.0).min((PAGE_W - 140.0) * h / w);
        let width = height * w / h;
        let x = 0.5 * (PAGE_W - width);
        let inner = strip_svg(svg);
        self.raw(&format!(
            "<svg x=\"{x:.1}\" y=\"{:.1}\" width=\"{width:.1}\" height=\"{height:.1}\" viewBox=\"0 0 {w} {h}\">{inner}</svg>",
            self.y + 10.0
        ));
        self.y += height + 20.0;
    }

    /// Space left on the page (user units).
    pub fn remaining(&self) -> f64 {
        PAGE_H - 60.0 - self.y
    }

    /// The page as a standalone A4 SVG document.
    pub fn svg(&self) -> String {
        format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"210mm\" height=\"297mm\" viewBox=\"0 0 {PAGE_W} {PAGE_H}\">\
             <rect width=\"{PAGE_W}\" height=\"{PAGE_H}\" fill=\"white\"/>{}</svg>",
            self.body
        )
    }
}

/// The content of an SVG document without its outer `<svg …>` element.
fn strip_svg(svg: &str) -> &str {
    let start = svg.find("<svg").and_then(|i| svg[i..].find('>').map(|j| i + j + 1)).unwrap_or(0);
    let end = svg.rfind("</svg>").unwrap_or(svg.len());
    &svg[start..end]
}

/// All pages stacked into one tall SVG (A4 pages 40 units apart).
pub fn document_svg(pages: &[String]) -> String {
    let gap = 40.0;
    let total = pages.len() as f64 * (PAGE_H + gap) - gap;
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"210mm\" height=\"{:.1}mm\" viewBox=\"0 0 {PAGE_W} {total}\"><rect width=\"{PAGE_W}\" height=\"{total}\" fill=\"#ddd\"/>",
        297.0 * total / PAGE_H
    );
    for (i, p) in pages.iter().enumerate() {
        s.push_str(&format!(
            "<svg x=\"0\" y=\"{:.1}\" width=\"{PAGE_W}\" height=\"{PAGE_H}\" viewBox=\"0 0 {PAGE_W} {PAGE_H}\">{}</svg>",
            i as f64 * (PAGE_H + gap),
            strip_svg(p)
        ));
    }
    s.push_str("</svg>");
    s
}

/// usvg options with the embedded DejaVu Sans as the only (and sans-serif) font.
pub fn usvg_options() -> usvg::Options<'static> {
    let mut opt = usvg::Options::default();
    let db = opt.fontdb_mut();
    db.load_font_data(dejavu::sans::regular().to_vec());
    db.load_font_data(dejavu::sans::bold().to_vec());
    db.set_sans_serif_family("DejaVu Sans");
    opt
}

/// Parse an SVG with the embedded font; returns the tree.
pub fn parse_svg(svg: &str) -> Result<usvg::Tree, String> {
    usvg::Tree::from_str(svg, &usvg_options()).map_err(|e| format!("invalid SVG: {e}"))
}

/// Number of text nodes usvg keeps (with the font) — equals the number of `<text` elements
/// when no text was dropped.
pub fn text_nodes(tree: &usvg::Tree) -> usize {
    fn walk(g: &usvg::Group) -> usize {
        g.children()
            .iter()
            .map(|n| match n {
                usvg::Node::Group(g) => walk(g),
                usvg::Node::Text(_) => 1,
                _ => 0,
            })
            .sum()
    }
    walk(tree.root())
}

/// A PDF with one A4 page per SVG page.
pub fn pdf(pages: &[String]) -> Result<Vec<u8>, String> {
    let mut alloc = Ref::new(1);
    let catalog = alloc.bump();
    let tree_id = alloc.bump();
    let mut doc = Pdf::new();
    let mut page_ids = Vec::new();
    let mut chunks = Vec::new();
    for svg in pages {
        let tree = parse_svg(svg)?;
        let (chunk, xref) =
            svg2pdf::to_chunk(&tree, svg2pdf::ConversionOptions::default()).map_err(|e| format!("svg2pdf: {e}"))?;
        let mut map = HashMap::new();
        let chunk = chunk.renumber(|old| *map.entry(old).or_insert_with(|| alloc.bump()));
        let xobj = *map.get(&xref).ok_or("svg2pdf: missing XObject")?;
        let page_id = alloc.bump();
        let content_id = alloc.bump();
        page_ids.push(page_id);
        let mut content = Content::new();
        content.transform([595.0, 0.0, 0.0, 842.0, 0.0, 0.0]).x_object(Name(b"S1"));
        doc.stream(content_id, &content.finish());
        let mut page = doc.page(page_id);
        page.media_box(Rect::new(0.0, 0.0, 595.0, 842.0));
        page.parent(tree_id);
        page.contents(content_id);
        page.resources().x_objects().pair(Name(b"S1"), xobj);
        page.finish();
        chunks.push(chunk);
    }
    doc.catalog(catalog).pages(tree_id);
    doc.pages(tree_id).kids(page_ids.iter().copied()).count(page_ids.len() as i32);
    for c in &chunks {
        doc.extend(c);
    }
    Ok(doc.finish())
}
