// MathJax configuration for pymdownx.arithmatex (generic mode). It runs before the MathJax script
// (javascripts/mathjax/tex-svg-full.js, copied into the site by docs/hooks/offline_math.py: no CDN), which reads
// window.MathJax at startup and typesets the page; on instant navigation (mkdocs-material's document$) the new
// page is typeset again once MathJax has started. The table of contents (nav) is typeset too.
window.MathJax = {
  tex: {
    inlineMath: [["\\(", "\\)"]],
    displayMath: [["\\[", "\\]"]],
    processEscapes: true,
    processEnvironments: true,
  },
  options: {
    ignoreHtmlClass: ".*|",
    processHtmlClass: "arithmatex|md-nav__link|md-ellipsis",
  },
};

if (typeof document$ !== "undefined") {
  document$.subscribe(() => {
    if (!window.MathJax.startup || !window.MathJax.startup.promise) {
      return; // first load: MathJax typesets the page itself when it starts
    }
    window.MathJax.startup.promise.then(() => {
      window.MathJax.typesetClear();
      window.MathJax.texReset();
      return window.MathJax.typesetPromise();
    });
  });
}
