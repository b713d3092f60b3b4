//! The page: markup (maud), its stylesheet and script, and the embedded uPlot files. The
//! script only sends values and draws the server's numbers.

use maud::{html, Markup, PreEscaped, DOCTYPE};

const UPLOT_JS: &str = include_str!("../assets/uPlot.iife.min.js");
const UPLOT_CSS: &str = include_str!("../assets/uPlot.min.css");
const STUDIO_JS: &str = include_str!("../assets/studio.js");
const STUDIO_CSS: &str = include_str!("../assets/studio.css");

/// An embedded asset by name: (content type, body).
pub fn asset(name: &str) -> Option<(&'static str, &'static str)> {
    match name {
        "uPlot.iife.min.js" => Some(("text/javascript; charset=utf-8", UPLOT_JS)),
        "uPlot.min.css" => Some(("text/css; charset=utf-8", UPLOT_CSS)),
        "studio.js" => Some(("text/javascript; charset=utf-8", STUDIO_JS)),
        "studio.css" => Some(("text/css; charset=utf-8", STUDIO_CSS)),
        _ => None,
    }
}

fn panel(title: &str, body: Markup) -> Markup {
    html! { section.panel { h2 { (title) } (body) } }
}

/// The whole page; its content is filled in by `studio.js` from `/api/model`.
pub fn page() -> String {
    let m = html! {
        (DOCTYPE)
        html lang="en" {
            head {
                meta charset="utf-8";
                meta name="viewport" content="width=device-width, initial-scale=1";
                title { "aris studio" }
                link rel="icon" href="data:,";
                link rel="stylesheet" href="/assets/uPlot.min.css";
                link rel="stylesheet" href="/assets/studio.css";
            }
            body data-redraws="0" {
                header {
                    h1 { "aris studio " span #title {} }
                    p #file {}
                }
                div #error hidden { pre #error-text {} }
                main {
                    aside {
                        (panel("Parameters", html! {
                            p.note { "Sliders span a decade either way of the file's value; the number fields take any value the file's validation accepts (SI units). Enter applies a typed value." }
                            table #params { tbody {} }
                        }))
                        (panel("View", html! {
                            label { "sweep from " input #from-hz type="text" size="8"; " Hz" }
                            label { " to " input #to-hz type="text" size="8"; " Hz" }
                            br;
                            label { "rotor " input #blades type="text" size="3"; " blades at " input #rpm type="text" size="6"; " rpm" }
                            p.note #rotor-note {}
                        }))
                        (panel("Save as", html! {
                            p.note { "Writes the changed values into a copy of the file beside it, comments kept (each changed line marked “# studio: was …”). The model file itself is never written." }
                            input #save-name type="text" size="28";
                            " "
                            button #save type="button" { "Save as" }
                            p #save-status {}
                        }))
                    }
                    div.results {
                        (panel("Tuning", html! {
                            div #tuning {}
                        }))
                        (panel("Transmissibility", html! {
                            div #amp {}
                            div #phase {}
                            p.note #marks {}
                        }))
                        (panel("Time history (steady state)", html! {
                            label { "channel " select #time-channel {} }
                            p.note #excitation {}
                            div #time {}
                        }))
                        p.note #timing {}
                    }
                }
                script src="/assets/uPlot.iife.min.js" {}
                script src="/assets/studio.js" {}
                (PreEscaped(""))
            }
        }
    };
    m.into_string()
}
